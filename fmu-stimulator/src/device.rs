//! The RehaStim 2 at the end of a serial line: its Init handshake, the channel list
//! mode's commands and their acknowledgements, over a [`Link`] (the serial port, or a
//! test's stand-in).

use sciencemode2::{self as sm, Answer, ChannelListMode, ChannelPulse, DecodeError};
use std::time::{Duration, Instant};

/// Bytes to and from the device.
pub trait Link: Send {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), String>;
    /// Read what is there within `timeout`: Ok(0) when nothing came.
    fn read(&mut self, buffer: &mut [u8], timeout: Duration) -> Result<usize, String>;
}

/// The serial port at 460,800 baud, 8 data bits, even parity, 1 stop bit.
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    name: String,
}

impl SerialLink {
    pub fn open(name: &str) -> Result<SerialLink, String> {
        let port = serialport::new(name, sm::BAUD_RATE)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::Even)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(10))
            .open()
            .map_err(|e| format!("could not open the serial port {name}: {e}"))?;
        Ok(SerialLink {
            port,
            name: name.to_string(),
        })
    }
}

/// A hang-up (the other end gone: EPIPE, EIO, end of file) in plain words.
fn closed_or(port: &str, doing: &str, e: &std::io::Error) -> String {
    use std::io::ErrorKind::*;
    let hung_up = matches!(
        e.kind(),
        BrokenPipe | UnexpectedEof | ConnectionReset | NotConnected
    ) || e.raw_os_error() == Some(5);
    if hung_up {
        format!("{port}: the line was closed (the device unplugged?): {e}")
    } else {
        format!("{doing} {port}: {e}")
    }
}

impl Link for SerialLink {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), String> {
        std::io::Write::write_all(&mut self.port, bytes)
            .and_then(|_| std::io::Write::flush(&mut self.port))
            .map_err(|e| closed_or(&self.name, "writing to", &e))
    }

    fn read(&mut self, buffer: &mut [u8], timeout: Duration) -> Result<usize, String> {
        self.port
            .set_timeout(timeout.max(Duration::from_millis(1)))
            .map_err(|e| format!("{}: {e}", self.name))?;
        match std::io::Read::read(&mut self.port, buffer) {
            Ok(0) => Err(format!(
                "{}: the line was closed (the device unplugged?)",
                self.name
            )),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(closed_or(&self.name, "reading from", &e)),
        }
    }
}

/// What went wrong with the device, as `deviceState` codes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DeviceError {
    /// no answer within the timeout (or the line closed)
    NoAnswer(String),
    /// the device reported an electrode error (StimulationError -2)
    Electrode(String),
    /// the device reported another stimulation error (emergency switch, module)
    Device(String),
    /// bytes that are not the answer expected
    Protocol(String),
}

impl DeviceError {
    pub fn message(&self) -> &str {
        match self {
            DeviceError::NoAnswer(m)
            | DeviceError::Electrode(m)
            | DeviceError::Device(m)
            | DeviceError::Protocol(m) => m,
        }
    }
}

/// A RehaStim 2 in the channel list mode.
pub struct Rehastim2 {
    link: Box<dyn Link>,
    port: String,
    number: u8,
    received: Vec<u8>,
    answer_timeout: Duration,
    pub initialised: bool,
    pub stimulating: bool,
    /// when the handshake's InitAck was sent: an Init that crossed it on the line (the
    /// device repeats Init every 0.1 s until it reads the InitAck) is answered again,
    /// not taken for a restart
    acknowledged_at: Option<Instant>,
    /// Some(mode) when the device sent no Init (a session before this one had
    /// acknowledged it) and was resumed through GetStimulationMode
    pub resumed_from_mode: Option<u8>,
}

/// What asking a silent device for its mode found.
enum Resumed {
    /// it answered and is ready for InitChannelListMode
    Ready,
    /// nothing answered: wait for an Init again
    NoAnswer,
    /// an Init came instead (the device had just been switched on): to be answered
    Init(u8),
}

/// How long after the InitAck a repeated Init is one that crossed it on the line.
const INIT_CROSSING: Duration = Duration::from_millis(250);

/// How long the host waits for an Init before it asks an already initialised device
/// (which sends none) for its mode.
const INIT_WAIT: Duration = Duration::from_millis(300);

/// How long the line must stay quiet after an Init before it is answered, so that the
/// Inits the device queued before the port was opened are all read first.
const INIT_QUIET: Duration = Duration::from_millis(20);

impl Rehastim2 {
    /// Wait for the device's Init (it sends one when the host connects) and answer
    /// InitAck, within `init_timeout`.
    pub fn connect(
        link: Box<dyn Link>,
        port: &str,
        init_timeout: Duration,
        answer_timeout: Duration,
    ) -> Result<Rehastim2, DeviceError> {
        let mut device = Rehastim2 {
            link,
            port: port.to_string(),
            number: 0,
            received: Vec::new(),
            answer_timeout,
            initialised: false,
            stimulating: false,
            acknowledged_at: None,
            resumed_from_mode: None,
        };
        let deadline = Instant::now() + init_timeout;
        loop {
            // a device that was just switched on (or reset) sends Init every 0.1 s until
            // it is acknowledged; one that a session before this one acknowledged sends
            // none, and is asked what it is doing instead (GetStimulationMode)
            let wait_for_init = (Instant::now() + INIT_WAIT).min(deadline);
            let init = match device.next_answer(wait_for_init)? {
                Some((_, Answer::Init { number })) => number,
                Some(_) => continue,
                None if Instant::now() >= deadline => {
                    return Err(DeviceError::NoAnswer(format!(
                        "{}: the RehaStim 2 sent no Init within {} s and did not answer GetStimulationMode (is it on, and is this its port?)",
                        port,
                        init_timeout.as_secs_f64()
                    )));
                }
                None => match device.resume_initialised()? {
                    Resumed::Ready => return Ok(device),
                    Resumed::NoAnswer => continue,
                    Resumed::Init(number) => number,
                },
            };
            // the Inits sent before the port was opened wait on the line: the last of
            // them is answered
            let mut number = init;
            while let Some((_, Answer::Init { number: later })) =
                device.next_answer(Instant::now() + INIT_QUIET)?
            {
                number = later;
            }
            device.send(&sm::init_ack(number))?;
            device.acknowledged_at = Some(Instant::now());
            return Ok(device);
        }
    }

    /// Ask a device that sends no Init what it is doing (GetStimulationMode): an
    /// initialised device answers; one still in the channel list mode (a session
    /// before this one that ended without a Stop) is stopped first.
    fn resume_initialised(&mut self) -> Result<Resumed, DeviceError> {
        // this one packet's header is stuffed as the protocol says: the number is read
        // as it is
        let sent = self.number;
        self.send(&sm::get_stimulation_mode(self.number))?;
        let deadline = Instant::now() + self.answer_timeout;
        loop {
            match self.next_answer(deadline)? {
                None => return Ok(Resumed::NoAnswer),
                Some((_, Answer::Init { number })) => return Ok(Resumed::Init(number)),
                Some((number, Answer::GetStimulationModeAck { result, mode }))
                    if number == sent =>
                {
                    if result != 0 {
                        return Err(DeviceError::Protocol(format!(
                            "{}: the RehaStim 2 refused GetStimulationMode (result {result})",
                            self.port
                        )));
                    }
                    if mode != 0 {
                        // in the channel list mode of a session before this one (which
                        // ended without a Stop): stopped before this session initialises
                        // its own channels
                        self.initialised = true;
                        self.stop_channel_list_mode()?;
                    }
                    self.resumed_from_mode = Some(mode);
                    return Ok(Resumed::Ready);
                }
                Some(_) => continue,
            }
        }
    }

    fn send(&mut self, packet: &[u8]) -> Result<(), DeviceError> {
        self.link.write_all(packet).map_err(DeviceError::NoAnswer)?;
        self.number = self.number.wrapping_add(1);
        Ok(())
    }

    /// The next answer before `deadline` with its packet number, None when none came.
    fn next_answer(&mut self, deadline: Instant) -> Result<Option<(u8, Answer)>, DeviceError> {
        loop {
            // a whole packet already received?
            if let Some(start) = self.received.iter().position(|b| *b == sm::START) {
                if start > 0 {
                    let junk = sm::hex(&self.received[..start]);
                    self.received.drain(..start);
                    return Err(DeviceError::Protocol(format!(
                        "{}: bytes that are no packet from the RehaStim 2: {junk}",
                        self.port
                    )));
                }
                match sm::decode(&self.received) {
                    Ok((frame, used)) => {
                        self.received.drain(..used);
                        return Ok(Some((frame.number, Answer::from_frame(&frame))));
                    }
                    Err(DecodeError::Invalid(why)) => {
                        self.received.clear();
                        return Err(DeviceError::Protocol(format!(
                            "{}: a malformed packet from the RehaStim 2: {why}",
                            self.port
                        )));
                    }
                    Err(DecodeError::Incomplete) => {}
                }
            } else if !self.received.is_empty() {
                let junk = sm::hex(&self.received);
                self.received.clear();
                return Err(DeviceError::Protocol(format!(
                    "{}: bytes that are no packet from the RehaStim 2: {junk}",
                    self.port
                )));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let mut buffer = [0u8; 256];
            let n = self
                .link
                .read(&mut buffer, deadline - now)
                .map_err(DeviceError::NoAnswer)?;
            self.received.extend_from_slice(&buffer[..n]);
        }
    }

    /// Send `packet` and wait for its acknowledgement `expected`; a StimulationError on
    /// the way ends stimulation and is the error.
    fn exchange(
        &mut self,
        packet: Vec<u8>,
        what: &str,
        expected: fn(&Answer) -> Option<i8>,
    ) -> Result<(), DeviceError> {
        // the device echoes the packet number it read (a reserved number goes out in
        // pysciencemode's form, XORed in place, and is read and echoed so)
        let sent = sm::number_as_sent(self.number);
        self.send(&packet)?;
        let deadline = Instant::now() + self.answer_timeout;
        loop {
            let Some((number, answer)) = self.next_answer(deadline)? else {
                return Err(DeviceError::NoAnswer(format!(
                    "{}: the RehaStim 2 did not acknowledge {what} within {} s",
                    self.port,
                    self.answer_timeout.as_secs_f64()
                )));
            };
            if let Answer::StimulationError { code } = answer {
                self.stimulating = false;
                let words = answer.words().unwrap_or("stimulation error");
                let message = format!(
                    "{}: the RehaStim 2 stopped stimulating: {words} (StimulationError {code})",
                    self.port
                );
                return Err(if code == -2 {
                    DeviceError::Electrode(message)
                } else {
                    DeviceError::Device(message)
                });
            }
            if let Some(result) = expected(&answer) {
                if number != sent {
                    // an acknowledgement of an earlier packet (or of none): the
                    // device and this host disagree on what was answered
                    return Err(DeviceError::Protocol(format!(
                        "{}: the RehaStim 2 acknowledged packet {number} while {what} (packet {sent}) was awaited: an answer to nothing this host is waiting for",
                        self.port
                    )));
                }
                if result == 0 {
                    return Ok(());
                }
                return Err(DeviceError::Protocol(format!(
                    "{}: the RehaStim 2 refused {what}: {} (result {result})",
                    self.port,
                    sm::stimulation_error_words(result)
                        .unwrap_or("unknown error")
                        .trim()
                )));
            }
            if let Answer::UnknownCommand = answer {
                return Err(DeviceError::Protocol(format!(
                    "{}: the RehaStim 2 did not know {what} (UnknownCommand)",
                    self.port
                )));
            }
            // an Init that crossed the handshake's InitAck: answered again
            if let Answer::Init { .. } = answer {
                if self
                    .acknowledged_at
                    .is_some_and(|at| at.elapsed() <= INIT_CROSSING)
                {
                    self.send(&sm::init_ack(number))?;
                    continue;
                }
            }
            // an Init (the device restarted) or another answer: not the one waited for
            if let Answer::Init { .. } = answer {
                self.initialised = false;
                self.stimulating = false;
                return Err(DeviceError::Protocol(format!(
                    "{}: the RehaStim 2 restarted (it sent Init) while {what} was awaited",
                    self.port
                )));
            }
        }
    }

    pub fn init_channel_list_mode(&mut self, mode: &ChannelListMode) -> Result<(), DeviceError> {
        let packet =
            sm::init_channel_list_mode(self.number, mode).map_err(DeviceError::Protocol)?;
        self.exchange(packet, "InitChannelListMode", |a| match a {
            Answer::InitChannelListModeAck { result } => Some(*result),
            _ => None,
        })?;
        self.initialised = true;
        Ok(())
    }

    pub fn start_channel_list_mode(&mut self, pulses: &[ChannelPulse]) -> Result<(), DeviceError> {
        let packet =
            sm::start_channel_list_mode(self.number, pulses).map_err(DeviceError::Protocol)?;
        self.exchange(packet, "StartChannelListMode", |a| match a {
            Answer::StartChannelListModeAck { result } => Some(*result),
            _ => None,
        })?;
        self.stimulating = pulses.iter().any(|p| p.pulse_width > 0 && p.current > 0);
        Ok(())
    }

    /// StopChannelListMode: sent first, then its acknowledgement awaited; the device is
    /// taken as stopped once the packet is out, whatever it answers.
    pub fn stop_channel_list_mode(&mut self) -> Result<(), DeviceError> {
        let packet = sm::stop_channel_list_mode(self.number);
        let result = self.exchange(packet, "StopChannelListMode", |a| match a {
            Answer::StopChannelListModeAck { result } => Some(*result),
            _ => None,
        });
        self.stimulating = false;
        self.initialised = false;
        result
    }

    /// The Stop packet alone, without waiting (for a fault, where the device may be
    /// gone): best effort.
    pub fn send_stop(&mut self) {
        let packet = sm::stop_channel_list_mode(self.number);
        let _ = self.send(&packet);
        self.stimulating = false;
        self.initialised = false;
    }
}

impl Drop for Rehastim2 {
    /// Whatever ends the session (fmi2FreeInstance, a panic unwinding), the device is
    /// told to stop.
    fn drop(&mut self) {
        if self.initialised || self.stimulating {
            self.send_stop();
        }
    }
}
