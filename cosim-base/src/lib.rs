//! `cosim-base`: the ground floor of the general master, what every floor above needs and
//! nothing of FMI: the errors by kind and their exit statuses, bounded reading of text
//! inputs, files written whole or not at all, positions in a text, whether a process
//! runs, the process-wide request to stop, and messages that never fail the command.
//!
//! Inside this crate (as in every crate of the house) a file names what it uses where it
//! is defined, never through this file: the re-exports below are for the floors above.
// unsafe code only to ask the system whether a process runs (`process`)
#![deny(unsafe_code)]

pub mod atomic;
pub mod error;
pub mod input;
pub mod process;
pub mod say;
pub mod stop;
pub mod text;

pub use error::{Error, io_error, io_error_text};
pub use input::{MAX_TEXT_INPUT_BYTES, check_input_file, read_input_bytes, read_input_text};
pub use say::say;
