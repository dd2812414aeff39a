//! Positions in a text input, as its errors name them.

/// The line (from 1) of byte `offset` of `text`; past the end, the last line.
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}
