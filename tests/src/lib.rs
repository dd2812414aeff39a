//! Helpers for tests through the packaged FMUs.
#![forbid(unsafe_code)]

use fmi_boundary::import::{FmuInstance, Library, LogMessage, LogSink};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// The GUIDs, derived from the modelDescription as the FMUs derive them.
pub fn plant_guid() -> String {
    fmi_boundary::description::guid::<fes_plant::FesPlant>()
}

pub fn controller_guid() -> String {
    fmi_boundary::description::guid::<fes_controller::FesController>()
}

pub fn stimulator_guid() -> String {
    fmi_boundary::description::guid::<fes_stimulator::FesStimulator>()
}

pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The three FMUs of `folder` (target/fmu or target/fmu/fmi3), unpacked into `cell`'s
/// temporary folder once per test process.
fn unpacked(cell: &'static OnceLock<tempfile::TempDir>, folder: &str) -> &'static Path {
    cell.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temporary folder");
        for model in ["FesPlant", "FesController", "FesStimulator"] {
            let fmu = workspace().join(folder).join(format!("{model}.fmu"));
            let file = std::fs::File::open(&fmu).unwrap_or_else(|e| {
                panic!(
                    "{}: {e}; build the FMUs first with scripts/build-fmus",
                    fmu.display()
                )
            });
            zip::ZipArchive::new(file)
                .unwrap()
                .extract(dir.path().join(model))
                .unwrap();
        }
        dir
    })
    .path()
}

/// Unpack target/fmu/<name>.fmu once per test process and load its library.
pub fn library(name: &str) -> Arc<Library> {
    static UNPACKED: OnceLock<tempfile::TempDir> = OnceLock::new();
    let so = unpacked(&UNPACKED, "target/fmu")
        .join(name)
        .join("binaries/linux64")
        .join(format!("{name}.so"));
    Library::load(&so).unwrap()
}

/// The same binary behind its FMI 3.0 API (every binary exports both): loaded from
/// target/fmu/fmi3/<name>.fmu's x86_64-linux folder.
pub fn library3(name: &str) -> Arc<fmi_boundary::import3::Library3> {
    static UNPACKED: OnceLock<tempfile::TempDir> = OnceLock::new();
    let so = unpacked(&UNPACKED, "target/fmu/fmi3")
        .join(name)
        .join("binaries/x86_64-linux")
        .join(format!("{name}.so"));
    fmi_boundary::import3::Library3::load(&so).unwrap()
}

/// An FMI 3.0 co-simulation instance of target/fmu/fmi3/<name>.fmu, its messages kept.
pub fn instantiate3(
    name: &str,
    instance_name: &str,
) -> (
    fmi_boundary::import3::Fmu3Instance,
    Arc<Mutex<Vec<LogMessage>>>,
) {
    let token = match name {
        "FesPlant" => fmi_boundary::description::instantiation_token::<fes_plant::FesPlant>(),
        "FesStimulator" => {
            fmi_boundary::description::instantiation_token::<fes_stimulator::FesStimulator>()
        }
        _ => fmi_boundary::description::instantiation_token::<fes_controller::FesController>(),
    };
    let (sink, messages) = recording_sink();
    let instance = fmi_boundary::import3::Fmu3Instance::instantiate(
        library3(name),
        instance_name,
        &token,
        "",
        sink,
        false,
    )
    .unwrap();
    (instance, messages)
}

/// A log sink that keeps every message, for assertions.
pub fn recording_sink() -> (LogSink, Arc<Mutex<Vec<LogMessage>>>) {
    let messages = Arc::new(Mutex::new(Vec::new()));
    let keep = messages.clone();
    (
        LogSink::new(move |m| keep.lock().unwrap().push(m.clone())),
        messages,
    )
}

pub fn instantiate(name: &str, instance_name: &str) -> (FmuInstance, Arc<Mutex<Vec<LogMessage>>>) {
    let guid = match name {
        "FesPlant" => plant_guid(),
        "FesStimulator" => stimulator_guid(),
        _ => controller_guid(),
    };
    let (sink, messages) = recording_sink();
    let instance =
        FmuInstance::instantiate(library(name), instance_name, &guid, "", sink, false).unwrap();
    (instance, messages)
}

/// Value references, as in modelDescription/*.xml.
pub mod vr {
    pub const PLANT_STIMULATION: u32 = 0;
    pub const PLANT_RESET: u32 = 0;
    pub const PLANT_POSITION: u32 = 1;
    pub const PLANT_VELOCITY: u32 = 2;
    pub const PLANT_K_M2: u32 = 19;
    pub const PLANT_K_B2: u32 = 20;
    pub const PLANT_WN: u32 = 21;
    pub const CONTROLLER_POSITION: u32 = 0;
    pub const CONTROLLER_VELOCITY: u32 = 1;
    pub const STIMULATION: u32 = 10;
    pub const PD_OUTPUT: u32 = 11;
    pub const REFERENCE: u32 = 12;
    pub const LEARNED_OFFSET: u32 = 13;
    pub const CONSTRAINT: u32 = 14;
    pub const TRIAL: u32 = 16;
    pub const RESET_PLANT: u32 = 17;
    pub const VELOCITY_STOPPED: u32 = 26;
    pub const VELOCITY_STOP_LIMIT: u32 = 136;
    pub const MODE: u32 = 100;
    pub const L: u32 = 105;
    pub const MAX_STIMULATION: u32 = 113;
    pub const TRIAL_DURATION: u32 = 114;
    pub const COMMUNICATION_STEP: u32 = 115;
    pub const FEEDTHROUGH: u32 = 121;
    pub const START_X: u32 = 116;
    pub const START_Y: u32 = 117;
    pub const END_X: u32 = 118;
    pub const END_Y: u32 = 119;
}

/// Plant + controller connected in dependency order, stepped through the C API.
pub struct Loop {
    pub plant: FmuInstance,
    pub controller: FmuInstance,
    pub index: u64,
    pub step: f64,
}

impl Loop {
    /// Deserialise saved plant and controller states (fmi2SerializeFMUstate bytes) into
    /// this loop, which continues from communication point `index`.
    pub fn restore(&mut self, plant: &[u8], controller: &[u8], index: u64) {
        let p = self.plant.deserialize_state(plant).unwrap();
        let c = self.controller.deserialize_state(controller).unwrap();
        self.plant.set_state(&p).unwrap();
        self.controller.set_state(&c).unwrap();
        self.plant.free_state(p).unwrap();
        self.controller.free_state(c).unwrap();
        self.index = index;
    }

    pub fn new(mode: i32, gain: f64) -> Loop {
        Self::configured(mode, gain, |_, _| {})
    }

    /// The whole muscle: the plant's Hill model with fatigue (muscleModel 60, fatigue
    /// 61) behind the controller's linearisation (127), with a 1 s rest (128).
    pub fn whole_muscle(mode: i32, gain: f64) -> Loop {
        Self::configured(mode, gain, |plant, controller| {
            plant.set_integer(&[60], &[1]).unwrap();
            plant.set_boolean(&[61], &[1]).unwrap();
            controller.set_boolean(&[127], &[1]).unwrap();
            controller.set_real(&[128], &[1.0]).unwrap();
        })
    }

    /// Instantiated, with `configure` given (plant, controller) in Initialization Mode.
    pub fn configured(
        mode: i32,
        gain: f64,
        configure: impl FnOnce(&mut FmuInstance, &mut FmuInstance),
    ) -> Loop {
        let (mut plant, _) = instantiate("FesPlant", "plant");
        let (mut controller, _) = instantiate("FesController", "controller");
        for i in [&mut plant, &mut controller] {
            i.setup_experiment(0.0, None).unwrap();
            i.enter_initialization_mode().unwrap();
        }
        controller.set_integer(&[vr::MODE], &[mode]).unwrap();
        controller.set_real(&[vr::L], &[gain]).unwrap();
        configure(&mut plant, &mut controller);
        for i in [&mut plant, &mut controller] {
            i.exit_initialization_mode().unwrap();
        }
        Loop {
            plant,
            controller,
            index: 0,
            step: 0.05,
        }
    }

    /// One communication step; returns (reference, position, stimulation, learned offset) at its start.
    pub fn step(&mut self) -> [f64; 4] {
        let mut y = [0.0; 2];
        self.plant
            .get_real(&[vr::PLANT_POSITION, vr::PLANT_VELOCITY], &mut y)
            .unwrap();
        self.controller
            .set_real(&[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY], &y)
            .unwrap();
        let mut u = [0.0; 3];
        self.controller
            .get_real(
                &[vr::STIMULATION, vr::REFERENCE, vr::LEARNED_OFFSET],
                &mut u,
            )
            .unwrap();
        let mut reset = [0];
        self.controller
            .get_boolean(&[vr::RESET_PLANT], &mut reset)
            .unwrap();
        self.plant
            .set_real(&[vr::PLANT_STIMULATION], &[u[0]])
            .unwrap();
        self.plant.set_boolean(&[vr::PLANT_RESET], &reset).unwrap();
        let t = self.index as f64 * self.step;
        self.controller.do_step(t, self.step).unwrap();
        self.plant.do_step(t, self.step).unwrap();
        self.index += 1;
        [u[1], y[0], u[0], u[2]]
    }
}
