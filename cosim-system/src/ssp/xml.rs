//! XML for SSP, read and written with quick-xml: a small element tree with resolved
//! namespaces and the line of every element (for errors), and a writer of such trees.

use quick_xml::XmlVersion;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::name::ResolveResult;

/// The SSP 1.0 namespaces (and the annotations we read) by their role.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Namespace {
    /// `http://ssp-standard.org/SSP1/SystemStructureDescription`
    Description,
    /// `http://ssp-standard.org/SSP1/SystemStructureCommon`
    Common,
    /// `http://ssp-standard.org/SSP1/SystemStructureParameterValues`
    ParameterValues,
    /// `http://ssp-standard.org/SSP1/SystemStructureParameterMapping`
    ParameterMapping,
    /// `http://ssp-standard.org/SSP1/SystemStructureSignalDictionary`
    SignalDictionary,
    /// the Open Simulation Platform's annotations (libcosim reads the step from them)
    OpenSimulationPlatform,
    /// this program's annotation
    FesIlc,
    /// any other namespace, or none
    Other,
}

pub const DESCRIPTION_URI: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const COMMON_URI: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub const PARAMETER_VALUES_URI: &str =
    "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
pub const PARAMETER_MAPPING_URI: &str =
    "http://ssp-standard.org/SSP1/SystemStructureParameterMapping";
pub const SIGNAL_DICTIONARY_URI: &str =
    "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary";
pub const OSP_URI: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
pub const FES_ILC_URI: &str = "urn:fes-ilc:ssp-annotations:1";

impl Namespace {
    fn of(uri: &str) -> Namespace {
        match uri {
            u if u == DESCRIPTION_URI => Namespace::Description,
            u if u == COMMON_URI => Namespace::Common,
            u if u == PARAMETER_VALUES_URI => Namespace::ParameterValues,
            u if u == PARAMETER_MAPPING_URI => Namespace::ParameterMapping,
            u if u == SIGNAL_DICTIONARY_URI => Namespace::SignalDictionary,
            u if u == OSP_URI => Namespace::OpenSimulationPlatform,
            u if u == FES_ILC_URI => Namespace::FesIlc,
            _ => Namespace::Other,
        }
    }
}

/// An element: its namespace and local name, unqualified attributes, children, and
/// where it starts (byte offset into the text it was read from, and line).
#[derive(Debug, Clone)]
pub struct Element {
    pub namespace: Namespace,
    /// the name as written (with its prefix), for messages
    pub qualified: String,
    pub local: String,
    pub attributes: Vec<(String, String)>,
    pub children: Vec<Element>,
    pub offset: usize,
    pub line: usize,
}

impl Element {
    pub fn is(&self, namespace: Namespace, local: &str) -> bool {
        self.namespace == namespace && self.local == local
    }

    pub fn attribute(&self, name: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    pub fn children_named<'a>(
        &'a self,
        namespace: Namespace,
        local: &'a str,
    ) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.is(namespace, local))
    }

    pub fn child(&self, namespace: Namespace, local: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.is(namespace, local))
    }
}

/// A problem with an XML text: its line and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct XmlError {
    pub line: usize,
    pub message: String,
}

/// The deepest nesting accepted (an SSD with a few nested systems needs about 12).
pub const MAX_DEPTH: usize = 64;

/// Read `text` into its root element. Comments, processing instructions and text
/// content are dropped (SSP 1.0 carries everything in elements and attributes).
pub fn parse(text: &str) -> Result<Element, XmlError> {
    // XML 1.0 section 2.2: a document holds only Chars; a parser must refuse the rest
    if let Some(at) = text.find(|c| !is_xml_char(c)) {
        let line = 1 + text[..at].matches('\n').count();
        let c = text[at..].chars().next().unwrap_or('\0');
        return Err(XmlError {
            line,
            message: format!("U+{:04X} is not a character XML 1.0 allows", c as u32),
        });
    }
    let mut reader = quick_xml::NsReader::from_str(text);
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    let (mut counted_to, mut line) = (0usize, 1usize);
    loop {
        let position = reader.buffer_position() as usize;
        // the line of the event about to be read, counted incrementally (linear time)
        let upto = position.min(text.len());
        if upto > counted_to {
            line += text.as_bytes()[counted_to..upto]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            counted_to = upto;
        }
        let (resolved, event) = match reader.read_resolved_event() {
            Ok((r, e)) => {
                let namespace = match r {
                    ResolveResult::Bound(ns) => Ok(Namespace::of(ns.as_ref())),
                    ResolveResult::Unbound => Ok(Namespace::Other),
                    ResolveResult::Unknown(prefix) => Err(prefix),
                };
                (namespace, e)
            }
            Err(e) => {
                let at = (reader.error_position() as usize).min(text.len());
                return Err(XmlError {
                    line: cosim_base::text::line_of(text, at),
                    message: format!("malformed XML: {e}"),
                });
            }
        };
        let (start, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                let done = stack.pop().ok_or_else(|| XmlError {
                    line,
                    message: "an end tag without a start tag".into(),
                })?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(done),
                    None => root = Some(done),
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let qualified = start.name().as_ref().to_string();
        let namespace = resolved.map_err(|prefix| XmlError {
            line,
            message: format!("<{qualified}> uses the prefix {prefix:?}, which is not declared"),
        })?;
        if root.is_some() {
            return Err(XmlError {
                line,
                message: format!("<{qualified}> follows the root element"),
            });
        }
        if stack.len() >= MAX_DEPTH {
            return Err(XmlError {
                line,
                message: format!("<{qualified}> is nested deeper than {MAX_DEPTH} elements"),
            });
        }
        let element = Element {
            namespace,
            local: start.local_name().as_ref().to_string(),
            attributes: attributes(start, &qualified, line)?,
            qualified,
            children: Vec::new(),
            offset: position,
            line,
        };
        if empty {
            match stack.last_mut() {
                Some(parent) => parent.children.push(element),
                None => root = Some(element),
            }
        } else {
            stack.push(element);
        }
    }
    if let Some(open) = stack.last() {
        return Err(XmlError {
            line: open.line,
            message: format!("<{}> is not closed", open.qualified),
        });
    }
    root.ok_or_else(|| XmlError {
        line: 1,
        message: "no root element".into(),
    })
}

/// The unqualified attributes (namespace declarations and prefixed attributes such as
/// xsi:schemaLocation are left out: SSP defines none of its own with a prefix).
fn attributes(
    element: &BytesStart,
    tag: &str,
    line: usize,
) -> Result<Vec<(String, String)>, XmlError> {
    let mut out: Vec<(String, String)> = Vec::new();
    for attribute in element.attributes() {
        let attribute = attribute.map_err(|e| XmlError {
            line,
            message: format!("malformed attribute in <{tag}>: {e}"),
        })?;
        let key = attribute.key.as_ref().to_string();
        if key == "xmlns" || key.contains(':') {
            continue;
        }
        let value = attribute
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| XmlError {
                line,
                message: format!("<{tag}> attribute {key}: {e}"),
            })?;
        // a character reference (&#1;) must not bring in what the text may not hold
        if let Some(c) = value.chars().find(|c| !is_xml_char(*c)) {
            return Err(XmlError {
                line,
                message: format!(
                    "<{tag}> attribute {key}: U+{:04X} is not a character XML 1.0 allows",
                    c as u32
                ),
            });
        }
        out.push((key, value.into_owned()));
    }
    Ok(out)
}

/// XML 1.0's Char: tab, line feed, carriage return and U+0020 on, without U+FFFE and
/// U+FFFF (a Rust char is never a surrogate).
pub fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r') || (c >= ' ' && c != '\u{FFFE}' && c != '\u{FFFF}')
}

/// An element to write: a qualified name (with the prefix the document declares),
/// attributes in order, children.
#[derive(Debug, Clone)]
pub struct Node {
    pub name: &'static str,
    pub attributes: Vec<(&'static str, String)>,
    pub children: Vec<Node>,
}

impl Node {
    pub fn new(name: &'static str) -> Node {
        Node {
            name,
            attributes: Vec::new(),
            children: Vec::new(),
        }
    }

    pub fn attribute(mut self, key: &'static str, value: impl Into<String>) -> Node {
        self.attributes.push((key, value.into()));
        self
    }

    pub fn child(mut self, child: Node) -> Node {
        self.children.push(child);
        self
    }

    pub fn children(mut self, children: impl IntoIterator<Item = Node>) -> Node {
        self.children.extend(children);
        self
    }
}

/// The first attribute of `node` or its descendants whose value holds a character XML
/// 1.0 does not allow (escaping cannot carry it): its element, name and value.
pub fn unwritable(node: &Node) -> Option<(&'static str, &'static str, &str)> {
    node.attributes
        .iter()
        .find(|(_, v)| !v.chars().all(is_xml_char))
        .map(|(k, v)| (node.name, *k, v.as_str()))
        .or_else(|| node.children.iter().find_map(unwritable))
}

/// Serialise `root` as a UTF-8 document with an XML declaration, indented by two
/// spaces; quick-xml escapes every attribute value.
pub fn write(root: &Node) -> Vec<u8> {
    let mut writer = quick_xml::Writer::new_with_indent(Vec::new(), b' ', 2);
    // writing into a Vec cannot fail
    let _ = writer.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)));
    write_node(&mut writer, root);
    let mut bytes = writer.into_inner();
    bytes.push(b'\n');
    bytes
}

fn write_node(writer: &mut quick_xml::Writer<Vec<u8>>, node: &Node) {
    let start = BytesStart::new(node.name)
        .with_attributes(node.attributes.iter().map(|(k, v)| (*k, v.as_str())));
    if node.children.is_empty() {
        let _ = writer.write_event(Event::Empty(start));
    } else {
        let _ = writer.write_event(Event::Start(start));
        for child in &node.children {
            write_node(writer, child);
        }
        let _ = writer.write_event(Event::End(BytesEnd::new(node.name)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_resolve_whatever_the_prefix() {
        let text = "<?xml version=\"1.0\"?>\n<a:SystemStructureDescription xmlns:a=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" version=\"1.0\">\n  <a:System name=\"s\"/>\n</a:SystemStructureDescription>\n";
        let root = parse(text).unwrap();
        assert!(root.is(Namespace::Description, "SystemStructureDescription"));
        assert_eq!(root.attribute("version"), Some("1.0"));
        let system = root.child(Namespace::Description, "System").unwrap();
        assert_eq!(system.line, 3);
        assert_eq!(system.attribute("name"), Some("s"));
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("<a>\n<b>\n</a>\n").unwrap_err();
        assert_eq!(e.line, 3, "{e:?}");
        let e = parse("<a>\n<x:b/>\n</a>").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("not declared"), "{e:?}");
        let e = parse("<a>\n<b>\n").unwrap_err();
        assert!(e.message.contains("not closed"), "{e:?}");
    }

    #[test]
    fn written_trees_read_back_with_escaped_values() {
        let node = Node::new("ssd:Root")
            .attribute("xmlns:ssd", DESCRIPTION_URI)
            .attribute("name", "a \"quoted\" <name> & more")
            .child(Node::new("ssd:Child").attribute("x", "1"));
        let text = String::from_utf8(write(&node)).unwrap();
        let root = parse(&text).unwrap();
        assert_eq!(root.attribute("name"), Some("a \"quoted\" <name> & more"));
        assert_eq!(root.children.len(), 1);
        assert!(root.children[0].is(Namespace::Description, "Child"));
    }

    #[test]
    fn characters_xml_does_not_allow_are_refused_raw_or_as_references() {
        let raw = "<?xml version=\"1.0\"?>\n<a x=\"b\u{1}c\"/>\n";
        let e = parse(raw).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("U+0001"), "{}", e.message);
        let reference = "<?xml version=\"1.0\"?>\n<a x=\"b&#1;c\"/>\n";
        let e = parse(reference).unwrap_err();
        assert!(e.message.contains("U+0001"), "{}", e.message);
        assert!(parse("<a x=\"tab\there\"/>").is_ok());
    }
}
