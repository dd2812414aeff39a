//! The program's log on stderr, with the level set by -v / -q. FMU messages arrive
//! here with target "fmu" and the instance name in the text.

use log::{Level, LevelFilter, Log, Metadata, Record};

struct StderrLog;

impl Log for StderrLog {
    fn enabled(&self, metadata: &Metadata) -> bool {
        metadata.level() <= log::max_level()
    }
    fn log(&self, record: &Record) {
        if self.enabled(record.metadata()) {
            let level = match record.level() {
                Level::Error => "error",
                Level::Warn => "warning",
                Level::Info => "info",
                Level::Debug => "debug",
                Level::Trace => "trace",
            };
            cosim::say(&format!("{level}: {}", record.args()));
        }
    }
    fn flush(&self) {}
}

static LOGGER: StderrLog = StderrLog;

/// verbosity: -1 quiet (errors only), 0 warnings, 1 info, 2 debug, 3+ trace.
pub fn init(verbosity: i32) {
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(match verbosity {
        i32::MIN..=-1 => LevelFilter::Error,
        0 => LevelFilter::Warn,
        1 => LevelFilter::Info,
        2 => LevelFilter::Debug,
        _ => LevelFilter::Trace,
    });
}
