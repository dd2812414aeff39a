//! FesStimulator: the controller's `stimulation` as the pulse width of a RehaStim 2
//! channel, step by step, and stimulation stopped on every fault.

use crate::device::{DeviceError, Link, Rehastim2, SerialLink};
use fmi_boundary::model::{DefaultExperiment, Events, Model, StepError, Unit, Variable};
use sciencemode2::{self as sm, ChannelListMode, ChannelPulse, PulseMode};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// `deviceState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DeviceState {
    /// connected and initialised, not stimulating (0)
    Ready = 0,
    /// the last pulse width sent is above 0 (1)
    Stimulating = 1,
    /// stopped: `enable` false, a refused input, fmi2Terminate or fmi2Reset (2)
    Stopped = 2,
    /// the device did not answer within `answerTimeout`, or the line closed (3)
    NoAnswer = 3,
    /// the device reported an electrode error (4)
    ElectrodeError = 4,
    /// the device's answer was not the one expected, or it refused a command (5)
    ProtocolError = 5,
    /// the device reported its emergency switch or its stimulation module (6)
    DeviceError = 6,
    /// before fmi2ExitInitializationMode: no device yet (7)
    NotConnected = 7,
}

/// The device session, shared by the model and its saved states (fmi2GetFMUstate): a
/// saved state does not own a second serial port.
#[derive(Clone, Default)]
pub struct Session(pub Arc<Mutex<Option<Rehastim2>>>);

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Session")
    }
}

/// How a test (or another transport) provides the link instead of the serial port.
pub type LinkOpener = fn(&str) -> Result<Box<dyn Link>, String>;

fn open_serial(port: &str) -> Result<Box<dyn Link>, String> {
    Ok(Box::new(SerialLink::open(port)?))
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FesStimulator {
    /// the serial device (`/dev/ttyUSB0`, `COM3`)
    pub port: String,
    /// the channel stimulated with the positive stimulation (1-8)
    pub channel: i32,
    /// the antagonist's channel, stimulated with the negative stimulation (0: none)
    pub antagonist_channel: i32,
    /// mA, for the session
    pub current: i32,
    /// mA: the clinician's limit on `current` (the device's own is 130)
    pub max_current: i32,
    /// us: the pulse width of stimulation 1 (the whole normalised pulse width)
    pub max_pulse_width: f64,
    /// ms between two pulses of a channel (8-1025 in 0.5 ms steps)
    pub stimulation_interval: f64,
    /// s the device has to acknowledge a command
    pub answer_timeout: f64,
    /// s the device has to send its Init after the port is opened
    pub init_timeout: f64,
    /// how many times faster than the wall clock simulated time may reach the device
    /// (1 at a patient; more only against an emulator)
    pub real_time_factor: f64,
    /// inputs
    pub stimulation: f64,
    pub enable: bool,
    /// outputs
    pub pulse_width: f64,
    pub antagonist_pulse_width: f64,
    pub device_state: DeviceState,
    #[serde(skip)]
    pub session: Session,
    #[serde(skip, default = "default_opener")]
    pub opener: LinkOpener,
    /// the stimulator's own clock: the wall-clock instant and the simulated time of the
    /// first step (set again after fmi2SetFMUstate)
    #[serde(skip)]
    clock: Option<(Instant, f64)>,
    /// when the last step ended (its last packet went out)
    #[serde(skip)]
    last_step_end: Option<Instant>,
}

/// A step may arrive this much before the wall clock reaches its time (the master's
/// jitter between points), no more.
pub const CLOCK_TOLERANCE: Duration = Duration::from_millis(20);

/// The longest wall-clock gap between two steps (from the end of one to the start of
/// the next) that the device bridges: below its own watchdog (about 1 s), which stops
/// it without a word after a longer silence.
pub const MAX_STEP_GAP: Duration = Duration::from_millis(750);

fn default_opener() -> LinkOpener {
    open_serial
}

impl Default for FesStimulator {
    fn default() -> Self {
        FesStimulator {
            // the same on every platform (the modelDescription, and so the GUID, is one):
            // on Windows a port is named COM3 and the like
            port: "/dev/ttyUSB0".into(),
            channel: 1,
            antagonist_channel: 0,
            current: 20,
            max_current: 40,
            max_pulse_width: 300.0,
            stimulation_interval: 25.0,
            answer_timeout: 0.1,
            init_timeout: 2.0,
            real_time_factor: 1.0,
            stimulation: 0.0,
            enable: true,
            pulse_width: 0.0,
            antagonist_pulse_width: 0.0,
            device_state: DeviceState::NotConnected,
            session: Session::default(),
            opener: open_serial,
            clock: None,
            last_step_end: None,
        }
    }
}

/// The pulse width for a stimulation in [0, 1] (us, whole): `stimulation` times
/// `max_pulse_width`; below the device's 20 us minimum (which it would deliver as 20 us,
/// more than asked) no pulse. None beyond the limit.
pub fn pulse_width_of(stimulation: f64, max_pulse_width: f64) -> Option<u16> {
    if !stimulation.is_finite() || stimulation > 1.0 {
        return None;
    }
    if stimulation <= 0.0 {
        return Some(0);
    }
    let width = (stimulation * max_pulse_width).round();
    if width < sm::MIN_PULSE_WIDTH_US as f64 {
        Some(0)
    } else {
        Some(width as u16)
    }
}

impl FesStimulator {
    /// Whether the last step sent a pulse width above 0 (the `stimulating` output).
    pub fn is_stimulating(&self) -> bool {
        self.device_state == DeviceState::Stimulating
    }

    fn check_parameters(&self) -> Result<(), String> {
        if self.port.trim().is_empty() || self.port.chars().any(char::is_control) {
            return Err(format!(
                "parameter port = {:?}: expected the device's path alone (/dev/ttyUSB0, COM3), without control characters such as a newline",
                self.port
            ));
        }
        if !(1..=8).contains(&self.channel) {
            return Err(format!(
                "parameter channel must be 1 to 8, got {}",
                self.channel
            ));
        }
        if !(0..=8).contains(&self.antagonist_channel) || self.antagonist_channel == self.channel {
            return Err(format!(
                "parameter antagonistChannel must be 0 (none) or a channel 1 to 8 other than channel {}, got {}",
                self.channel, self.antagonist_channel
            ));
        }
        if !(0..=sm::MAX_CURRENT_MA as i32).contains(&self.max_current) {
            return Err(format!(
                "parameter maxCurrent must be 0 to the device's {} mA, got {}",
                sm::MAX_CURRENT_MA,
                self.max_current
            ));
        }
        if !(0..=self.max_current).contains(&self.current) {
            return Err(format!(
                "parameter current must be 0 to maxCurrent = {} mA, got {}",
                self.max_current, self.current
            ));
        }
        if !(self.max_pulse_width >= sm::MIN_PULSE_WIDTH_US as f64
            && self.max_pulse_width <= sm::MAX_PULSE_WIDTH_US as f64)
        {
            return Err(format!(
                "parameter maxPulseWidth must be {} to {} us, got {}",
                sm::MIN_PULSE_WIDTH_US,
                sm::MAX_PULSE_WIDTH_US,
                self.max_pulse_width
            ));
        }
        if !(self.answer_timeout > 0.0 && self.answer_timeout <= 10.0) {
            return Err(format!(
                "parameter answerTimeout must be > 0 and at most 10 s, got {}",
                self.answer_timeout
            ));
        }
        if !(self.init_timeout > 0.0 && self.init_timeout <= 60.0) {
            return Err(format!(
                "parameter initTimeout must be > 0 and at most 60 s, got {}",
                self.init_timeout
            ));
        }
        if !(self.real_time_factor >= 1.0 && self.real_time_factor <= 10.0) {
            return Err(format!(
                "parameter realTimeFactor must be 1 (at a patient) to 10 (against an emulator), got {}",
                self.real_time_factor
            ));
        }
        self.channel_list_mode()
            .check()
            .map_err(|e| format!("parameter stimulationInterval: {e}"))
    }

    fn channels(&self) -> Vec<u8> {
        let mut channels = vec![self.channel as u8];
        if self.antagonist_channel > 0 {
            channels.push(self.antagonist_channel as u8);
        }
        channels.sort();
        channels
    }

    fn channel_list_mode(&self) -> ChannelListMode {
        ChannelListMode {
            channels: self.channels(),
            low_frequency_channels: Vec::new(),
            low_frequency_factor: 0,
            inter_pulse_interval: 2,
            main_stimulation_interval: self.stimulation_interval,
        }
    }

    fn answer_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.answer_timeout)
    }

    /// Stop the device now and say so in the outputs: waiting for the acknowledgement
    /// (`wait`) for an orderly stop, not after a fault, where the device may be gone.
    fn stop(&mut self, state: DeviceState, wait: bool) {
        let mut session = self.session.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(device) = session.as_mut() {
            if device.initialised || device.stimulating {
                if wait {
                    let _ = device.stop_channel_list_mode();
                } else {
                    device.send_stop();
                }
            }
        }
        self.pulse_width = 0.0;
        self.antagonist_pulse_width = 0.0;
        self.device_state = state;
    }

    fn fail(&mut self, error: DeviceError) -> StepError {
        let state = match &error {
            DeviceError::NoAnswer(_) => DeviceState::NoAnswer,
            DeviceError::Electrode(_) => DeviceState::ElectrodeError,
            DeviceError::Device(_) => DeviceState::DeviceError,
            DeviceError::Protocol(_) => DeviceState::ProtocolError,
        };
        self.stop(state, false);
        StepError::Error(format!("{}; stimulation stopped", error.message()))
    }

    /// Send this step's pulse widths (initialising the channel list mode again after a
    /// stop).
    fn stimulate(&mut self, primary: u16, antagonist: u16) -> Result<(), DeviceError> {
        let mode = self.channel_list_mode();
        let current = self.current as u8;
        let channels = self.channels();
        let mut session = self.session.0.lock().unwrap_or_else(|e| e.into_inner());
        let device = session.as_mut().ok_or_else(|| {
            DeviceError::NoAnswer(format!(
                "{}: no device session (a state restored from its serialized form owns no serial port)",
                self.port
            ))
        })?;
        if !device.initialised {
            device.init_channel_list_mode(&mode)?;
        }
        let pulses: Vec<ChannelPulse> = channels
            .iter()
            .map(|c| {
                let width = if *c as i32 == self.channel {
                    primary
                } else {
                    antagonist
                };
                ChannelPulse {
                    mode: PulseMode::Single,
                    pulse_width: width,
                    current: if width > 0 { current } else { 0 },
                }
            })
            .collect();
        device.start_channel_list_mode(&pulses)
    }
}

/// The stimulator's variable table, the single truth for its modelDescription.
static VARIABLES: &[Variable<FesStimulator>] = crate::variables::variable_table!(FesStimulator);

impl Model for FesStimulator {
    const MODEL_NAME: &'static str = "FesStimulator";
    const MODEL_IDENTIFIER: &'static str = "FesStimulator";
    const DESCRIPTION: &'static str = "HASOMED RehaStim 2 over ScienceMode2's channel list mode: the controller's stimulation (the normalised pulse width of the whole muscle) as the pulse width of a channel at a fixed current, stopped on every fault";
    const VARIABLE_STEP: bool = true;

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn units() -> &'static [Unit] {
        crate::variables::UNITS
    }

    fn default_experiment() -> DefaultExperiment {
        DefaultExperiment {
            start_time: 0.0,
            stop_time: 10.0,
            step_size: 0.05,
        }
    }

    fn exit_initialization(
        &mut self,
        _start_time: f64,
        _stop_time: Option<f64>,
    ) -> Result<(), String> {
        self.check_parameters()?;
        let link = (self.opener)(&self.port)?;
        let mut device = Rehastim2::connect(
            link,
            &self.port,
            Duration::from_secs_f64(self.init_timeout),
            self.answer_timeout(),
        )
        .map_err(|e| e.message().to_string())?;
        device
            .init_channel_list_mode(&self.channel_list_mode())
            .map_err(|e| format!("{}; (InitChannelListMode)", e.message()))?;
        *self.session.0.lock().unwrap_or_else(|e| e.into_inner()) = Some(device);
        self.device_state = DeviceState::Ready;
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64, _events: &mut Events) -> Result<(), StepError> {
        let result = self.step_at(time, step, Instant::now());
        self.last_step_end = Some(Instant::now());
        result
    }

    fn fail_safe(&mut self) {
        // the instance enters the error state (a refused input, a failed step): the
        // Stop goes out at once, without waiting for an answer; a fault's state stays
        let state = match self.device_state {
            DeviceState::Ready | DeviceState::Stimulating | DeviceState::NotConnected => {
                DeviceState::Stopped
            }
            fault => fault,
        };
        self.stop(state, false);
    }

    fn state_restored(&mut self) {
        // a saved state's deviceState is what the device did then: say what it does now
        self.device_state = self.live_state();
        // the restored time is not the wall clock's: the next step starts the clock anew
        self.clock = None;
    }

    fn release(&mut self) {
        self.stop(DeviceState::Stopped, true);
        // the port closes with the last holder of the session
        self.session
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
    }
}

impl FesStimulator {
    /// What the device is doing, from the session itself.
    fn live_state(&self) -> DeviceState {
        let session = self.session.0.lock().unwrap_or_else(|e| e.into_inner());
        match session.as_ref() {
            None => DeviceState::NotConnected,
            Some(d) if d.stimulating => DeviceState::Stimulating,
            Some(d) if d.initialised => DeviceState::Ready,
            Some(_) => DeviceState::Stopped,
        }
    }

    /// The step from `time`, arriving at the wall-clock instant `now`.
    fn step_at(&mut self, time: f64, step: f64, now: Instant) -> Result<(), StepError> {
        // the device stops by itself when the host has sent nothing for about 1 s: a
        // step that long would let it stop between steps
        if step > 0.5 {
            self.stop(DeviceState::Stopped, true);
            return Err(StepError::Error(format!(
                "communication step {step} s: at most 0.5 s, so that every step reaches the RehaStim 2 within its watchdog (about 1 s); stimulation stopped"
            )));
        }
        // a master that hung (or paces too slowly): the device's watchdog may have
        // stopped it in the gap, and a Start now would restart it unannounced
        if let Some(end) = self.last_step_end {
            let gap = now.saturating_duration_since(end);
            if gap > MAX_STEP_GAP {
                self.stop(DeviceState::Stopped, false);
                return Err(StepError::Error(format!(
                    "fmi2DoStep at t = {time} s came {:.3} s after the previous step ended, more than {} s: the RehaStim 2's own watchdog (about 1 s) may have stopped it unannounced; stimulation stopped (a new session needs a new instance, or fmi2Reset and a new initialisation)",
                    gap.as_secs_f64(),
                    MAX_STEP_GAP.as_secs_f64()
                )));
            }
        }
        // never faster than the wall clock (times realTimeFactor), whatever the master
        match self.clock {
            None => self.clock = Some((now, time)),
            Some((wall, start)) => {
                let due = (time - start) / self.real_time_factor;
                let elapsed = now.saturating_duration_since(wall).as_secs_f64();
                if elapsed + CLOCK_TOLERANCE.as_secs_f64() < due {
                    self.stop(DeviceState::Stopped, false);
                    return Err(StepError::Error(format!(
                        "fmi2DoStep at t = {time} s arrived {:.1} ms before the wall clock reached it ({elapsed:.3} s after the first step at t = {start} s, realTimeFactor {}; tolerance {} ms): a stimulator at a patient must be stepped in real time (fes-ilc run --real-time); stimulation stopped",
                        (due - elapsed) * 1e3,
                        self.real_time_factor,
                        CLOCK_TOLERANCE.as_millis()
                    )));
                }
            }
        }
        if !self.enable {
            if self.device_state != DeviceState::Stopped {
                self.stop(DeviceState::Stopped, true);
            }
            return Ok(());
        }
        let s = self.stimulation;
        // beyond [-1, 1] stops, with or without an antagonist (without one a negative
        // stimulation within it is no pulse)
        let (primary, antagonist) = if !(-1.0..=1.0).contains(&s) {
            (None, None)
        } else if s >= 0.0 || self.antagonist_channel == 0 {
            (pulse_width_of(s, self.max_pulse_width), Some(0))
        } else {
            (Some(0), pulse_width_of(-s, self.max_pulse_width))
        };
        let (Some(primary), Some(antagonist)) = (primary, antagonist) else {
            self.stop(DeviceState::Stopped, true);
            return Err(StepError::Error(format!(
                "stimulation = {s}: expected a finite number within [-1, 1] (the normalised pulse width); stimulation stopped"
            )));
        };
        if let Err(e) = self.stimulate(primary, antagonist) {
            return Err(self.fail(e));
        }
        self.pulse_width = primary as f64;
        self.antagonist_pulse_width = antagonist as f64;
        self.device_state = if primary > 0 || antagonist > 0 {
            DeviceState::Stimulating
        } else {
            DeviceState::Ready
        };
        Ok(())
    }
}
