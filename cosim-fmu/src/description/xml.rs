//! Reading a modelDescription.xml's elements, shared by the FMI 2.0 and FMI 3.0 readers:
//! each element with its attributes, its parents and its line; the attributes' checked
//! values; nesting and malformed XML refused with their line.

use super::model_description::DescriptionError;
use cosim_base::text;
use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};
use std::collections::HashMap;

/// The deepest element nesting accepted (a modelDescription needs five).
pub(crate) const MAX_DEPTH: usize = 64;

fn line_of(text: &str, position: u64) -> usize {
    text::line_of(text, position as usize)
}

pub(crate) fn attributes(
    element: &BytesStart,
    line: usize,
) -> Result<HashMap<String, String>, DescriptionError> {
    let mut map = HashMap::new();
    let tag = element.name().as_ref().to_string();
    for attribute in element.attributes() {
        let attribute = attribute.map_err(|e| DescriptionError {
            line,
            message: format!("malformed attribute in <{tag}>: {e}"),
        })?;
        let key = attribute.key.as_ref().to_string();
        let value = attribute
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| DescriptionError {
                line,
                message: format!("<{tag}> attribute {key}: {e}"),
            })?;
        map.insert(key, value.into_owned());
    }
    Ok(map)
}

pub(crate) fn flag(map: &HashMap<String, String>, name: &str) -> bool {
    map.get(name).is_some_and(|v| v == "true" || v == "1")
}

pub(crate) fn number(
    map: &HashMap<String, String>,
    name: &str,
    tag: &str,
    line: usize,
) -> Result<Option<f64>, DescriptionError> {
    map.get(name)
        .map(|v| {
            v.trim().parse::<f64>().map_err(|_| DescriptionError {
                line,
                message: format!("<{tag}> attribute {name}=\"{v}\" is not a number"),
            })
        })
        .transpose()
}

/// The fmiVersion attribute of the root element, if the text starts with one.
pub(crate) fn root_version(text: &str) -> Option<String> {
    let mut reader = quick_xml::Reader::from_str(text);
    loop {
        match reader.read_event().ok()? {
            Event::Start(e) | Event::Empty(e) => {
                return attributes(&e, 1).ok()?.get("fmiVersion").cloned();
            }
            Event::Eof => return None,
            _ => {}
        }
    }
}

/// One element of a modelDescription as [`walk`] hands it over.
pub(crate) struct Element<'a> {
    pub(crate) tag: &'a str,
    pub(crate) map: HashMap<String, String>,
    pub(crate) parent: Option<&'a str>,
    pub(crate) grandparent: Option<&'a str>,
    pub(crate) line: usize,
}

/// Every start or empty element of `text`, in order, with its attributes, its parent's
/// and grandparent's tags and its line (counted as the reader advances: linear in the
/// text); nesting deeper than [`MAX_DEPTH`] and malformed XML are errors with their line.
pub(crate) fn walk(
    text: &str,
    mut visit: impl FnMut(&Element) -> Result<(), DescriptionError>,
) -> Result<(), DescriptionError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack: Vec<String> = Vec::new();
    let (mut counted_to, mut line) = (0usize, 1usize);
    loop {
        let position = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| DescriptionError {
            line: line_of(text, reader.error_position()),
            message: format!("malformed XML: {e}"),
        })?;
        let upto = position.min(text.len());
        if upto > counted_to {
            line += text.as_bytes()[counted_to..upto]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            counted_to = upto;
        }
        let (element, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                stack.pop();
                continue;
            }
            Event::Eof => return Ok(()),
            _ => continue,
        };
        let tag = element.name().as_ref().to_string();
        if stack.len() >= MAX_DEPTH {
            return Err(DescriptionError {
                line,
                message: format!("<{tag}> is nested deeper than {MAX_DEPTH} elements"),
            });
        }
        let map = attributes(element, line)?;
        let n = stack.len();
        visit(&Element {
            tag: &tag,
            map,
            parent: n.checked_sub(1).map(|i| stack[i].as_str()),
            grandparent: n.checked_sub(2).map(|i| stack[i].as_str()),
            line,
        })?;
        if !empty {
            stack.push(tag);
        }
    }
}
