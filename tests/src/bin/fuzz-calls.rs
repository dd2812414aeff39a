//! A call-sequence fuzzer for the two packaged FMUs.
//!
//! ```text
//! fuzz-calls run   --fmu FesController --sequences 20000 --seed 1 [--jobs 2] [--first 0]
//! fuzz-calls child --fmu FesController --seed 1 --sequence 17 --library DIR/FesController.so
//! ```
//!
//! `run` unpacks the FMU once and runs every sequence in its own child process (`child`),
//! `--jobs` at a time. A sequence is drawn from (seed, index) alone, so a failure is
//! reproduced by its index. Each sequence instantiates one to three instances and makes
//! random calls over every exported fmi2 function, with valid and invalid arguments:
//! null and freed component pointers, a wrong GUID, huge and out-of-range value
//! references, null arrays with non-zero counts, NaN, infinities, 1e308 and denormals for
//! every Real input and parameter, bad steps and communication points, garbage and
//! truncated serialized states, and (one sequence in eight) several threads with their own
//! instances.
//!
//! `--api 3` runs the same kind of sequences through the FMI 3.0 API of the archive in
//! target/fmu/fmi3 (every fmi3 getter and setter with random value counts, arrays,
//! Configuration Mode and the structural parameter, fmi3DoStep's out-arguments, the
//! FMU state, foreign and null instances).
//!
//! A run fails on any child killed by a signal, any child that takes over 5 s, any
//! non-finite Real returned with fmi2OK, any stimulation outside +-maxStimulation, and any
//! byte the FMU writes to the child's stderr (the child itself writes nothing there).
#![allow(clippy::too_many_lines)]

use fmi_boundary::import::{FmuInstance, Library, LogSink};
use fmi_boundary::import3::{Fmu3Instance, Library3};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A child is a hang when it has computed this long (CPU time: a busy loop, such as the
/// K_B2 = 1e40 one this fuzzer found), or when it has been alive [`WALL_TIMEOUT`] (a
/// child blocked on something). CPU time, not wall time, so that a loaded machine, on
/// which a child of a few milliseconds' work may wait seconds for a core, does not make
/// hangs of quick sequences.
const TIMEOUT: Duration = Duration::from_secs(5);
const WALL_TIMEOUT: Duration = Duration::from_secs(120);

/// The CPU time process `pid` has used (user and system), from /proc (Linux; in
/// USER_HZ, 100 a second on every Linux); None when it cannot be read (the child ended).
fn cpu_time(pid: u32) -> Option<Duration> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // the fields after the command's name, which is in parentheses and may hold spaces
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of stat(5): 12th and 13th after the name
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

/// For `child --stats`: how deep the sequence got.
static STEPS: AtomicUsize = AtomicUsize::new(0);
static STEPPABLE: AtomicUsize = AtomicUsize::new(0);

/// What the fuzzer knows of each FMU: its GUID and value references by type.
struct Target {
    name: &'static str,
    guid: fn() -> String,
    reals: &'static [u32],
    integers: &'static [u32],
    booleans: &'static [u32],
    /// value reference of `stimulation` (an output) and `maxStimulation` (a parameter)
    stimulation: Option<(u32, u32)>,
    /// the FMU's required communication step, if any
    step: f64,
    /// FMI 3.0: the instantiation token, the Booleans' value references (unique over
    /// all types there), the Float64 arrays and the UInt64 structural parameters
    token: fn() -> String,
    fmi3_booleans: &'static [u32],
    arrays: &'static [u32],
    structural: &'static [u32],
}

const PLANT: Target = Target {
    name: "FesPlant",
    guid: integration_tests::plant_guid,
    reals: &[
        0, 1, 2, 3, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 30, 31,
    ],
    integers: &[],
    booleans: &[0],
    stimulation: None,
    step: 0.05,
    token: || fmi_boundary::description::instantiation_token::<fes_plant::FesPlant>(),
    fmi3_booleans: &[6],
    arrays: &[],
    structural: &[],
};

const CONTROLLER: Target = Target {
    name: "FesController",
    guid: integration_tests::controller_guid,
    reals: &[
        0, 1, 10, 11, 12, 13, 14, 18, 19, 20, 21, 22, 23, 101, 102, 103, 105, 107, 110, 111, 112,
        113, 114, 115, 116, 117, 118, 119, 200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210,
        211, 212,
    ],
    integers: &[16, 100, 104, 106, 108, 109, 120, 121],
    booleans: &[15, 17],
    stimulation: Some((10, 113)),
    step: 0.05,
    token: || fmi_boundary::description::instantiation_token::<fes_controller::FesController>(),
    fmi3_booleans: &[15, 17, 25, 127],
    arrays: &[31, 32, 130, 131],
    structural: &[30],
};

/// The stimulator on its default port, which no test machine has: every call sequence
/// meets its refusals (the port at fmi2ExitInitializationMode, steps without a device)
const STIMULATOR: Target = Target {
    name: "FesStimulator",
    guid: integration_tests::stimulator_guid,
    reals: &[5, 6, 7, 8, 10, 20, 21],
    integers: &[1, 2, 3, 4, 23],
    booleans: &[11, 22],
    stimulation: None,
    step: 0.05,
    token: || fmi_boundary::description::instantiation_token::<fes_stimulator::FesStimulator>(),
    fmi3_booleans: &[11, 22],
    arrays: &[],
    structural: &[],
};

fn target(name: &str) -> Option<&'static Target> {
    [&PLANT, &CONTROLLER, &STIMULATOR]
        .into_iter()
        .find(|t| t.name == name)
}

/// SplitMix64: small, seedable, and the same on every machine.
struct Random(u64);

impl Random {
    fn new(seed: u64, index: u64) -> Random {
        let mut r = Random(seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        r.next();
        r
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, one_in: u64) -> bool {
        self.next() % one_in == 0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
    /// A Real: mostly ordinary, often extreme.
    fn real(&mut self) -> f64 {
        match self.below(12) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => self.pick(&[1e308, -1e308, f64::MAX, f64::MIN]),
            4 => self.pick(&[5e-324, -5e-324, f64::MIN_POSITIVE, 1e-300]),
            5 => self.pick(&[0.0, -0.0, 1.0, -1.0, 0.05, 10.0]),
            6 => (self.unit() - 0.5) * 1e6,
            7 => self.pick(&[1e9, 1e40, 1e90, 1e300, -1e40]),
            _ => (self.unit() - 0.5) * 4.0,
        }
    }
    fn integer(&mut self) -> i32 {
        match self.below(6) {
            0 => self.pick(&[i32::MIN, i32::MAX, -1, 1_000_000]),
            _ => self.below(5) as i32 - 1,
        }
    }
    fn value_reference(&mut self, known: &[u32]) -> u32 {
        match self.below(10) {
            0 => self.pick(&[u32::MAX, 1 << 20, 999, 4]),
            _ if known.is_empty() => self.next() as u32 % 300,
            _ => self.pick(known),
        }
    }
}

/// What a child found wrong (it exits 3 with this on stdout).
struct Violation(String);

struct Child<'a> {
    target: &'a Target,
    library: Arc<Library>,
    random: Random,
    /// each live instance, its next communication point, and its maxStimulation
    instances: Vec<(FmuInstance, f64, f64)>,
    freed: Vec<usize>,
    /// one call in `chaos` is drawn from every kind of call; the others keep to the
    /// ordinary life (steps, inputs, outputs), so that sequences also get deep
    chaos: u64,
}

impl Child<'_> {
    fn instantiate(&mut self) {
        let guid = if self.random.chance(10) {
            "{wrong}".to_string()
        } else {
            (self.target.guid)()
        };
        let name = format!("i{}", self.instances.len());
        let logging = self.random.chance(2);
        let sink = LogSink::new(|_| {});
        if let Ok(instance) = FmuInstance::instantiate(
            self.library.clone(),
            &name,
            &guid,
            "file:///tmp",
            sink,
            logging,
        ) {
            self.instances.push((instance, 0.0, 5.0));
        }
    }

    fn check_reals(
        &self,
        vrs: &[u32],
        values: &[f64],
        max_stimulation: f64,
    ) -> Result<(), Violation> {
        for (vr, v) in vrs.iter().zip(values) {
            if !v.is_finite() {
                return Err(Violation(format!(
                    "fmi2GetReal returned OK with {v} for value reference {vr}"
                )));
            }
            if let Some((stimulation, _)) = self.target.stimulation {
                if *vr == stimulation && v.abs() > max_stimulation {
                    return Err(Violation(format!(
                        "stimulation {v} outside +-{max_stimulation}"
                    )));
                }
            }
        }
        Ok(())
    }

    fn call(&mut self) -> Result<(), Violation> {
        if self.instances.is_empty() || self.random.chance(40) {
            self.instantiate();
            return Ok(());
        }
        let i = self.random.below(self.instances.len());
        let t = self.target;
        let r = &mut self.random;
        let op = if r.chance(self.chaos) {
            r.below(25)
        } else {
            r.pick(&[8, 20, 20, 21, 12, 16])
        };
        let (instance, next_time, max_stimulation) = &mut self.instances[i];
        match op {
            0 => {
                let start = if r.chance(4) { r.real() } else { 0.0 };
                let stop = if r.chance(2) {
                    Some(r.real().abs())
                } else {
                    None
                };
                let _ = instance.setup_experiment(start, stop);
                *next_time = start;
            }
            1 => {
                let _ = instance.enter_initialization_mode();
            }
            2 => {
                let _ = instance.exit_initialization_mode();
            }
            3 | 4 | 5 => {
                let n = 1 + r.below(3);
                let vrs: Vec<u32> = (0..n).map(|_| r.value_reference(t.reals)).collect();
                let values: Vec<f64> = (0..n).map(|_| r.real()).collect();
                if instance.set_real(&vrs, &values).is_ok() {
                    if let Some((_, max)) = t.stimulation {
                        for (vr, v) in vrs.iter().zip(&values) {
                            if *vr == max {
                                *max_stimulation = *v;
                            }
                        }
                    }
                }
            }
            6 => {
                let n = 1 + r.below(2);
                let vrs: Vec<u32> = (0..n).map(|_| r.value_reference(t.integers)).collect();
                let values: Vec<i32> = (0..n).map(|_| r.integer()).collect();
                let _ = instance.set_integer(&vrs, &values);
            }
            7 => {
                let vrs = [r.value_reference(t.booleans)];
                let _ = instance.set_boolean(&vrs, &[r.pick(&[0, 1, 2, -1])]);
            }
            8 | 9 | 10 => {
                let n = 1 + r.below(4);
                let vrs: Vec<u32> = (0..n).map(|_| r.value_reference(t.reals)).collect();
                let mut values = vec![0.0; n];
                let max = *max_stimulation;
                if instance.get_real(&vrs, &mut values).is_ok() {
                    return self.check_reals(&vrs, &values, max);
                }
            }
            11 => {
                let vrs = [r.value_reference(t.integers)];
                let _ = instance.get_integer(&vrs, &mut [0]);
                let vrs = [r.value_reference(t.booleans)];
                let _ = instance.get_boolean(&vrs, &mut [0]);
            }
            12 | 13 | 14 | 15 => {
                let (time, step) = match r.below(8) {
                    0 => (r.real(), r.real()),
                    1 => (
                        *next_time,
                        r.pick(&[0.0, -0.05, 0.1, 1e-300, 1e300, f64::NAN]),
                    ),
                    2 => (*next_time + r.pick(&[0.05, -0.05, 1e-9]), t.step),
                    _ => (*next_time, t.step),
                };
                if instance.do_step(time, step).is_ok() {
                    *next_time = time + step;
                    STEPS.fetch_add(1, Ordering::Relaxed);
                }
            }
            16 => {
                if let Ok(state) = instance.get_state() {
                    match r.below(4) {
                        0 => {
                            let _ = instance.set_state(&state);
                        }
                        1 => {
                            let _ = instance.free_state(state);
                        }
                        _ => {
                            if let Ok(mut bytes) = instance.serialize_state(&state) {
                                match r.below(4) {
                                    0 => bytes.truncate(r.below(bytes.len() + 1)),
                                    1 => {
                                        let k = r.below(bytes.len().max(1));
                                        if let Some(b) = bytes.get_mut(k) {
                                            *b = r.next() as u8;
                                        }
                                    }
                                    2 => bytes = (0..r.below(64)).map(|_| r.next() as u8).collect(),
                                    _ => {}
                                }
                                if let Ok(restored) = instance.deserialize_state(&bytes) {
                                    // a changed state that still reads restores its own
                                    // parameters, maxStimulation among them (a flipped
                                    // digit made it 9): the bound is the instance's again
                                    if instance.set_state(&restored).is_ok() {
                                        if let Some((_, max)) = t.stimulation {
                                            let mut value = [0.0];
                                            if instance.get_real(&[max], &mut value).is_ok() {
                                                *max_stimulation = value[0];
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
            17 => {
                let _ = if r.chance(2) {
                    instance.reset()
                } else {
                    instance.terminate()
                };
                *next_time = 0.0;
                *max_stimulation = 5.0;
            }
            18 => {
                // null arrays with non-zero counts, null components, freed components
                let (binding, component) = unsafe { instance.raw() };
                let freed = self.freed.last().copied();
                let r = &mut self.random;
                let target_component = match r.below(3) {
                    0 => std::ptr::null_mut(),
                    1 => freed.map_or(component, |f| f as *mut _),
                    _ => component,
                };
                let n = r.pick(&[1usize, 3, 1 << 20]);
                unsafe {
                    if let Ok(f) = binding.fmi2GetReal.as_ref() {
                        f(target_component, std::ptr::null(), n, std::ptr::null_mut());
                    }
                    if let Ok(f) = binding.fmi2SetInteger.as_ref() {
                        f(target_component, std::ptr::null(), n, std::ptr::null());
                    }
                    if let Ok(f) = binding.fmi2DoStep.as_ref() {
                        f(target_component, 0.0, 0.05, 1);
                    }
                    if let Ok(f) = binding.fmi2GetStringStatus.as_ref() {
                        f(target_component, 0, std::ptr::null_mut());
                    }
                    if let Ok(f) = binding.fmi2GetStatus.as_ref() {
                        let mut status = 0;
                        f(target_component, r.pick(&[0, 1, 2, 3, 99]), &mut status);
                    }
                    if let Ok(f) = binding.fmi2CancelStep.as_ref() {
                        f(target_component);
                    }
                    if let Ok(f) = binding.fmi2GetDirectionalDerivative.as_ref() {
                        f(
                            target_component,
                            std::ptr::null(),
                            n,
                            std::ptr::null(),
                            n,
                            std::ptr::null(),
                            std::ptr::null_mut(),
                        );
                    }
                    if let Ok(f) = binding.fmi2DeSerializeFMUstate.as_ref() {
                        let mut state = std::ptr::null_mut();
                        f(target_component, std::ptr::null(), n, &mut state);
                    }
                    if let Ok(f) = binding.fmi2SetDebugLogging.as_ref() {
                        f(target_component, 1, n, std::ptr::null());
                    }
                    // the rest of the API, with valid buffers where a count is given
                    let vrs = [r.value_reference(&[0, 1, 10, 12]), u32::MAX];
                    let mut reals = [0.0f64; 2];
                    let orders = [1i32, -7];
                    let mut strings: [*const std::ffi::c_char; 2] = [std::ptr::null(); 2];
                    let texts = [c"a".as_ptr(), std::ptr::null()];
                    if let Ok(f) = binding.fmi2GetString.as_ref() {
                        f(target_component, vrs.as_ptr(), 2, strings.as_mut_ptr());
                    }
                    if let Ok(f) = binding.fmi2SetString.as_ref() {
                        f(target_component, vrs.as_ptr(), 2, texts.as_ptr());
                    }
                    if let Ok(f) = binding.fmi2SetRealInputDerivatives.as_ref() {
                        f(
                            target_component,
                            vrs.as_ptr(),
                            2,
                            orders.as_ptr(),
                            reals.as_ptr(),
                        );
                    }
                    if let Ok(f) = binding.fmi2GetRealOutputDerivatives.as_ref() {
                        f(
                            target_component,
                            vrs.as_ptr(),
                            2,
                            orders.as_ptr(),
                            reals.as_mut_ptr(),
                        );
                        if reals.iter().any(|x| !x.is_finite()) {
                            return Err(Violation(
                                "fmi2GetRealOutputDerivatives wrote a non-finite value".into(),
                            ));
                        }
                    }
                    let kind = r.pick(&[0, 1, 2, 3, 99]);
                    if let Ok(f) = binding.fmi2GetRealStatus.as_ref() {
                        let mut x = 0.0;
                        if f(target_component, kind, &mut x) == 0 && !x.is_finite() {
                            return Err(Violation(
                                "fmi2GetRealStatus returned OK with a non-finite value".into(),
                            ));
                        }
                    }
                    if let Ok(f) = binding.fmi2GetIntegerStatus.as_ref() {
                        let mut x = 0;
                        f(target_component, kind, &mut x);
                    }
                    if let Ok(f) = binding.fmi2GetBooleanStatus.as_ref() {
                        let mut x = 0;
                        f(target_component, kind, &mut x);
                    }
                    if let Ok(f) = binding.fmi2SerializedFMUstateSize.as_ref() {
                        let mut size = 0usize;
                        // a state pointer the instance never handed out
                        f(target_component, 0x1234 as *mut _, &mut size);
                        f(target_component, std::ptr::null_mut(), std::ptr::null_mut());
                    }
                    if let Ok(f) = binding.fmi2SetFMUstate.as_ref() {
                        f(target_component, 0x5678 as *mut _);
                    }
                    if let Ok(f) = binding.fmi2GetTypesPlatform.as_ref() {
                        let p = f();
                        if p.is_null() {
                            return Err(Violation("fmi2GetTypesPlatform returned null".into()));
                        }
                    }
                    if let Ok(f) = binding.fmi2GetVersion.as_ref() {
                        let p = f();
                        if p.is_null() || std::ffi::CStr::from_ptr(p).to_bytes() != b"2.0" {
                            return Err(Violation("fmi2GetVersion is not \"2.0\"".into()));
                        }
                    }
                }
            }
            19 => {
                let (instance, _, _) = self.instances.swap_remove(i);
                let (_, component) = unsafe { instance.raw() };
                self.freed.push(component as usize);
                drop(instance);
            }
            20 => {
                // a run of ordinary steps, with inputs, so that trials end and learning runs
                let steps = 1 + r.below(450);
                for _ in 0..steps {
                    let vrs: Vec<u32> = t.reals.iter().copied().filter(|v| *v < 3).collect();
                    let values: Vec<f64> = vrs.iter().map(|_| (r.unit() - 0.5) * 0.6).collect();
                    let _ = instance.set_real(&vrs, &values);
                    if instance.do_step(*next_time, t.step).is_err() {
                        break;
                    }
                    STEPS.fetch_add(1, Ordering::Relaxed);
                    *next_time += t.step;
                }
                let mut values = vec![0.0; t.reals.len()];
                let max = *max_stimulation;
                if instance.get_real(t.reals, &mut values).is_ok() {
                    return self.check_reals(t.reals, &values, max);
                }
            }
            21..=23 => {
                // the ordinary life cycle, with random (often extreme) parameters, so that
                // sequences reach stepping and not only the error state
                let _ = instance.reset();
                *next_time = 0.0;
                *max_stimulation = 5.0;
                let _ = instance.setup_experiment(0.0, None);
                let _ = instance.enter_initialization_mode();
                for _ in 0..r.below(4) {
                    let vr = r.value_reference(t.reals);
                    let v = r.real();
                    if instance.set_real(&[vr], &[v]).is_ok() {
                        if let Some((_, max)) = t.stimulation {
                            if vr == max {
                                *max_stimulation = v;
                            }
                        }
                    }
                }
                if r.chance(3) {
                    let vr = r.value_reference(t.integers);
                    let v = r.integer();
                    let _ = instance.set_integer(&[vr], &[v]);
                }
                if instance.exit_initialization_mode().is_ok() {
                    STEPPABLE.fetch_add(1, Ordering::Relaxed);
                }
            }
            _ => {
                let (binding, component) = unsafe { instance.raw() };
                let categories = [
                    c"logEvents".as_ptr(),
                    c"logStatusError".as_ptr(),
                    c"bogus".as_ptr(),
                ];
                let n = r.below(4);
                if let Ok(f) = binding.fmi2SetDebugLogging.as_ref() {
                    unsafe { f(component, r.below(2) as i32, n, categories.as_ptr()) };
                }
            }
        }
        Ok(())
    }
}

fn run_sequence(
    target: &'static Target,
    library: Arc<Library>,
    seed: u64,
    index: u64,
) -> Result<(), Violation> {
    let mut random = Random::new(seed, index);
    if random.chance(8) {
        // several threads, each with its own instances
        let threads = 2 + random.below(3);
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                let library = library.clone();
                std::thread::spawn(move || {
                    let mut child = Child {
                        target,
                        library,
                        random: Random::new(seed ^ 0xABCD, index * 16 + k as u64),
                        instances: vec![],
                        freed: vec![],
                        chaos: 3,
                    };
                    for _ in 0..60 {
                        child.call()?;
                    }
                    Ok::<(), Violation>(())
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(result) => result?,
                Err(_) => return Err(Violation("a thread of the child panicked".into())),
            }
        }
        return Ok(());
    }
    let length = 5 + random.below(150);
    let chaos = random.pick(&[1, 2, 4, 10, 40]);
    let mut child = Child {
        target,
        library,
        random,
        instances: vec![],
        freed: vec![],
        chaos,
    };
    for _ in 0..length {
        child.call()?;
    }
    Ok(())
}

/// The FMI 3.0 counterpart of [`Child`].
struct Child3 {
    target: &'static Target,
    library: Arc<Library3>,
    random: Random,
    instances: Vec<(Fmu3Instance, f64, f64)>,
    freed: Vec<usize>,
    chaos: u64,
}

impl Child3 {
    fn call(&mut self) -> Result<(), Violation> {
        let t = self.target;
        if self.instances.is_empty() || self.random.chance(40) {
            let token = if self.random.chance(10) {
                "{wrong}".to_string()
            } else {
                (t.token)()
            };
            let name = format!("i{}", self.instances.len());
            let logging = self.random.chance(2);
            if let Ok(mut instance) = Fmu3Instance::instantiate(
                self.library.clone(),
                &name,
                &token,
                "/tmp/",
                LogSink::new(|_| {}),
                logging,
            ) {
                // most instances start an ordinary life, so that sequences get deep
                if !self.random.chance(4)
                    && instance.enter_initialization_mode().is_ok()
                    && instance.exit_initialization_mode().is_ok()
                {
                    STEPPABLE.fetch_add(1, Ordering::Relaxed);
                }
                self.instances.push((instance, 0.0, 5.0));
            }
            return Ok(());
        }
        let i = self.random.below(self.instances.len());
        let r = &mut self.random;
        let wild = r.chance(self.chaos);
        let op = if wild {
            r.below(17)
        } else {
            r.pick(&[7, 10, 10, 4, 8])
        };
        let (instance, next_time, max_stimulation) = &mut self.instances[i];
        // a value count near the right one: the sum of 1 per scalar and 201 per array
        let count = |r: &mut Random, vrs: &[u32]| -> usize {
            let right: usize = vrs
                .iter()
                .map(|v| if t.arrays.contains(v) { 201 } else { 1 })
                .sum();
            if !wild {
                return right;
            }
            match r.below(6) {
                0 => r.below(405),
                1 => right + 1,
                _ => right,
            }
        };
        let pick_reals = |r: &mut Random| -> Vec<u32> {
            let n = 1 + r.below(3);
            (0..n)
                .map(|_| match r.below(8) {
                    // the ordinary life reads and writes the inputs
                    _ if !wild => r.pick(&t.reals[..2]),
                    0 if !t.arrays.is_empty() => r.pick(t.arrays),
                    1 => 999_999,
                    _ => r.value_reference(t.reals),
                })
                .collect()
        };
        match op {
            0 => {
                let start = if r.chance(4) { r.real() } else { 0.0 };
                let stop = if r.chance(2) {
                    Some(r.real().abs())
                } else {
                    None
                };
                instance.setup_experiment(start, stop);
                let _ = instance.enter_initialization_mode();
                *next_time = start;
            }
            1 => {
                if instance.exit_initialization_mode().is_ok() {
                    STEPPABLE.fetch_add(1, Ordering::Relaxed);
                }
            }
            2 => {
                let _ = instance.enter_configuration_mode();
            }
            3 => {
                let _ = instance.exit_configuration_mode();
            }
            4 | 5 => {
                let vrs = pick_reals(r);
                let n = count(r, &vrs);
                let values: Vec<f64> = (0..n)
                    .map(|_| {
                        if wild && r.chance(3) {
                            r.real()
                        } else {
                            0.01 * r.unit()
                        }
                    })
                    .collect();
                if instance.set_float64(&vrs, &values).is_ok() {
                    if let Some((_, max)) = t.stimulation {
                        if let Some(k) = vrs.iter().position(|v| *v == max) {
                            if vrs.iter().all(|v| !t.arrays.contains(v)) {
                                *max_stimulation = values[k];
                            }
                        }
                    }
                }
            }
            6 => {
                let vrs = [r.value_reference(t.integers)];
                let _ = instance.set_int32(&vrs, &[r.integer()]);
                let vrs = [r.value_reference(t.fmi3_booleans)];
                let _ = instance.set_boolean(&vrs, &[r.chance(2)]);
                if !t.structural.is_empty() {
                    let value = r.pick(&[0u64, 1, 2, 101, 201, u64::MAX, 1 << 40]);
                    let _ = instance.set_uint64(&[r.pick(t.structural)], &[value]);
                }
            }
            7 | 8 | 9 => {
                let vrs = pick_reals(r);
                let n = count(r, &vrs);
                let mut values = vec![0.0; n];
                let max = *max_stimulation;
                if instance.get_float64(&vrs, &mut values).is_ok() {
                    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
                        return Err(Violation(format!(
                            "fmi3GetFloat64 returned OK with {bad} for {vrs:?}"
                        )));
                    }
                    if let Some((stimulation, _)) = t.stimulation {
                        if vrs.iter().all(|v| !t.arrays.contains(v)) {
                            for (vr, v) in vrs.iter().zip(&values) {
                                if *vr == stimulation
                                    && v.abs() > max.abs().max(5.0) * (1.0 + 1e-12)
                                {
                                    return Err(Violation(format!(
                                        "stimulation {v} beyond maxStimulation {max}"
                                    )));
                                }
                            }
                        }
                    }
                }
            }
            10 | 11 => {
                let (time, step) = match if wild { r.below(8) } else { 7 } {
                    0 => (r.real(), r.real()),
                    1 => (
                        *next_time,
                        r.pick(&[0.0, -0.05, 0.1, 1e-300, 1e300, f64::NAN]),
                    ),
                    2 => (*next_time + r.pick(&[0.05, -0.05, 1e-9]), t.step),
                    _ => (*next_time, t.step),
                };
                if let Ok(report) = instance.do_step(time, step) {
                    if report.event_handling_needed || report.early_return {
                        return Err(Violation(format!(
                            "fmi3DoStep reported an event or an early return: {report:?}"
                        )));
                    }
                    if !report.discarded {
                        *next_time = time + step;
                        STEPS.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            12 => {
                let _ = if r.chance(2) {
                    instance.reset()
                } else {
                    instance.terminate()
                };
                *next_time = 0.0;
                *max_stimulation = 5.0;
            }
            13 => {
                if let Ok(state) = instance.get_state() {
                    match r.below(3) {
                        0 => {
                            let _ = instance.set_state(&state);
                        }
                        1 => {
                            if let Ok(mut bytes) = instance.serialize_state(&state) {
                                if r.chance(2) && !bytes.is_empty() {
                                    let k = r.below(bytes.len());
                                    bytes[k] ^= 0x5a;
                                    bytes.truncate(r.below(bytes.len() + 1));
                                }
                                if let Ok(s) = instance.deserialize_state(&bytes) {
                                    // as in FMI 2.0: a changed state restores its own
                                    // maxStimulation
                                    if instance.set_state(&s).is_ok() {
                                        if let Some((_, max)) = t.stimulation {
                                            let mut value = [0.0];
                                            if instance.get_float64(&[max], &mut value).is_ok() {
                                                *max_stimulation = value[0];
                                            }
                                        }
                                    }
                                    let _ = instance.free_state(s);
                                }
                            }
                        }
                        _ => {}
                    }
                    let _ = instance.free_state(state);
                }
                let garbage: Vec<u8> = (0..r.below(64)).map(|_| r.next() as u8).collect();
                let _ = instance.deserialize_state(&garbage);
            }
            14 => {
                // null arrays with counts, null, freed and foreign instances
                // SAFETY: the pointers are for the FMU to refuse
                let (binding, own) = unsafe { instance.raw() };
                let freed = self.freed.last().copied();
                let target_instance = match r.below(3) {
                    0 => std::ptr::null_mut(),
                    1 => freed.map_or(own, |f| f as *mut _),
                    _ => own,
                };
                let n = r.pick(&[1usize, 3, 1 << 20]);
                let mut one = [0.0f64];
                unsafe {
                    if let Ok(f) = binding.fmi3GetFloat64.as_ref() {
                        f(target_instance, std::ptr::null(), n, one.as_mut_ptr(), 1);
                        f(
                            target_instance,
                            [10u32].as_ptr(),
                            1,
                            std::ptr::null_mut(),
                            n,
                        );
                    }
                    if let Ok(f) = binding.fmi3SetFloat64.as_ref() {
                        f(target_instance, [0u32].as_ptr(), 1, std::ptr::null(), n);
                    }
                    if let Ok(f) = binding.fmi3DoStep.as_ref() {
                        let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
                        let nulls = r.below(2) == 0;
                        f(
                            target_instance,
                            *next_time,
                            t.step,
                            true,
                            if nulls { std::ptr::null_mut() } else { &mut a },
                            &mut b,
                            &mut c,
                            &mut d,
                        );
                    }
                    if let Ok(f) = binding.fmi3GetFloat32.as_ref() {
                        let mut x = [0.0f32];
                        f(target_instance, [0u32].as_ptr(), 1, x.as_mut_ptr(), 1);
                    }
                    if let Ok(f) = binding.fmi3EnterEventMode.as_ref() {
                        f(target_instance);
                    }
                    if let Ok(f) = binding.fmi3SetDebugLogging.as_ref() {
                        let categories = [c"logEvents".as_ptr(), std::ptr::null()];
                        f(target_instance, true, r.below(3), categories.as_ptr());
                    }
                }
            }
            15 => {
                let strings = [r.value_reference(&[0, 4, 999])];
                let _ = instance.get_string(&strings);
                let _ = instance.set_string(&strings, &["/dev/null"]);
            }
            _ => {
                let (instance, _, _) = self.instances.remove(i);
                // SAFETY: only the address is kept, for the calls above to be refused
                let address = unsafe { instance.raw() }.1 as usize;
                drop(instance);
                self.freed.push(address);
            }
        }
        Ok(())
    }
}

fn run_sequence3(
    target: &'static Target,
    library: Arc<Library3>,
    seed: u64,
    index: u64,
) -> Result<(), Violation> {
    let mut random = Random::new(seed, index);
    let length = 5 + random.below(150);
    let chaos = random.pick(&[1, 2, 4, 10, 40]);
    let mut child = Child3 {
        target,
        library,
        random,
        instances: vec![],
        freed: vec![],
        chaos,
    };
    for _ in 0..length {
        child.call()?;
    }
    Ok(())
}

fn argument(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .cloned()
}

fn unpack(fmu: &Path, into: &Path, name: &str, folder: &str) -> Result<PathBuf, String> {
    let file = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", fmu.display()))?;
    archive
        .extract(into)
        .map_err(|e| format!("{}: {e}", fmu.display()))?;
    Ok(into
        .join("binaries")
        .join(folder)
        .join(format!("{name}.so")))
}

/// The outcome of one child, as the parent sees it.
fn judge(mut child: std::process::Child) -> Result<(), String> {
    let started = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                let mut out = String::new();
                let mut err = String::new();
                if let Some(mut s) = child.stdout.take() {
                    let _ = s.read_to_string(&mut out);
                }
                if let Some(mut s) = child.stderr.take() {
                    let _ = s.read_to_string(&mut err);
                }
                if !err.is_empty() {
                    return Err(format!("wrote to stderr: {}", err.trim()));
                }
                return match status.code() {
                    Some(0) => Ok(()),
                    Some(code) => Err(format!("exit {code}: {}", out.trim())),
                    None => Err(format!("killed by a signal ({status})")),
                };
            }
            Ok(None)
                if cpu_time(child.id()).is_some_and(|t| t > TIMEOUT)
                    || started.elapsed() > WALL_TIMEOUT =>
            {
                let cpu = cpu_time(child.id()).unwrap_or_default();
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "no answer after {:.1} s of CPU time, {:.0} s in all (hang)",
                    cpu.as_secs_f64(),
                    started.elapsed().as_secs_f64()
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_micros(200)),
            Err(e) => return Err(format!("wait: {e}")),
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let Some(target) = argument(&args, "--fmu").as_deref().and_then(target) else {
        eprintln!(
            "usage: fuzz-calls run|child --fmu FesPlant|FesController|FesStimulator [--sequences N] [--seed S] [--jobs J] [--first K]"
        );
        return ExitCode::from(2);
    };
    let seed: u64 = argument(&args, "--seed")
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let fmi3 = argument(&args, "--api").as_deref() == Some("3");
    match args.get(1).map(String::as_str) {
        Some("child") => {
            let Some(library) = argument(&args, "--library") else {
                return ExitCode::from(2);
            };
            let index: u64 = argument(&args, "--sequence")
                .and_then(|s| s.parse().ok())
                .unwrap_or(0);
            let outcome = if fmi3 {
                match Library3::load(Path::new(&library)) {
                    Ok(l) => run_sequence3(target, l, seed, index),
                    Err(e) => {
                        println!("cannot load {library}: {e}");
                        return ExitCode::from(4);
                    }
                }
            } else {
                match Library::load(Path::new(&library)) {
                    Ok(l) => run_sequence(target, l, seed, index),
                    Err(e) => {
                        println!("cannot load {library}: {e}");
                        return ExitCode::from(4);
                    }
                }
            };
            if args.iter().any(|a| a == "--stats") {
                println!(
                    "initialisations that succeeded: {}, successful fmi2DoStep: {}",
                    STEPPABLE.load(Ordering::Relaxed),
                    STEPS.load(Ordering::Relaxed)
                );
            }
            match outcome {
                Ok(()) => ExitCode::SUCCESS,
                Err(Violation(message)) => {
                    println!("{message}");
                    ExitCode::from(3)
                }
            }
        }
        Some("run") => {
            let sequences: u64 = argument(&args, "--sequences")
                .and_then(|s| s.parse().ok())
                .unwrap_or(1000);
            let first: u64 = argument(&args, "--first")
                .and_then(|s| s.parse().ok())
                .unwrap_or(0);
            let jobs: usize = argument(&args, "--jobs")
                .and_then(|s| s.parse().ok())
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
            let fmu = argument(&args, "--fmu-file")
                .map(PathBuf::from)
                .unwrap_or_else(|| {
                    integration_tests::workspace()
                        .join(if fmi3 {
                            "target/fmu/fmi3"
                        } else {
                            "target/fmu"
                        })
                        .join(format!("{}.fmu", target.name))
                });
            let work = match tempfile::tempdir() {
                Ok(w) => w,
                Err(e) => {
                    eprintln!("temporary folder: {e}");
                    return ExitCode::from(2);
                }
            };
            let folder = if fmi3 { "x86_64-linux" } else { "linux64" };
            let library = match unpack(&fmu, work.path(), target.name, folder) {
                Ok(l) => l,
                Err(e) => {
                    eprintln!("{e}");
                    return ExitCode::from(2);
                }
            };
            let me = std::env::current_exe().expect("the fuzzer knows its own path");
            let next = AtomicUsize::new(0);
            let failures = Mutex::new(Vec::new());
            let started = Instant::now();
            std::thread::scope(|scope| {
                for _ in 0..jobs {
                    scope.spawn(|| {
                        loop {
                            let k = next.fetch_add(1, Ordering::Relaxed) as u64;
                            if k >= sequences {
                                break;
                            }
                            let index = first + k;
                            let child = Command::new(&me)
                                .args(["child", "--fmu", target.name, "--seed", &seed.to_string()])
                                .args(["--api", if fmi3 { "3" } else { "2" }])
                                .args(["--sequence", &index.to_string(), "--library"])
                                .arg(&library)
                                .stdin(Stdio::null())
                                .stdout(Stdio::piped())
                                .stderr(Stdio::piped())
                                .spawn();
                            let outcome = match child {
                                Ok(c) => judge(c),
                                Err(e) => Err(format!("spawn: {e}")),
                            };
                            if let Err(message) = outcome {
                                failures
                                    .lock()
                                    .unwrap_or_else(|e| e.into_inner())
                                    .push((index, message));
                            }
                        }
                    });
                }
            });
            let mut failures = failures.into_inner().unwrap_or_else(|e| e.into_inner());
            failures.sort_by_key(|(index, _)| *index);
            let limit: usize = argument(&args, "--show")
                .and_then(|s| s.parse().ok())
                .unwrap_or(20);
            println!(
                "{}{}: {sequences} sequences (seed {seed}, from {first}) in {:.1} s, {jobs} at a time: {} failed",
                target.name,
                if fmi3 { " (FMI 3.0)" } else { "" },
                started.elapsed().as_secs_f64(),
                failures.len()
            );
            for (index, message) in failures.iter().take(limit) {
                println!("  sequence {index}: {message}");
                println!(
                    "    reproduce: fuzz-calls child --fmu {} --seed {seed} --sequence {index} --library <unpacked .so>",
                    target.name
                );
            }
            if failures.is_empty() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        _ => ExitCode::from(2),
    }
}
