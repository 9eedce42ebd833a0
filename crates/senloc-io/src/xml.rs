//! A small, strict XML reader for GPX tracks: elements, attributes and text, each with the
//! line it starts on. (The gpx crate keeps no positions and its errors name no line, and a
//! user with a bad GPX file needs the line.)
//!
//! It reads well-formed XML 1.0 as GPS loggers write it: the declaration, comments,
//! processing instructions, a DOCTYPE, CDATA, the five named entities and character
//! references. Namespace prefixes are dropped from names (`gpx:trkpt` is `trkpt`).

/// The deepest nesting of elements the reader accepts.
const MAX_DEPTH: usize = 64;

/// An element of the tree.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Element {
    /// The local name (without a namespace prefix).
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Element>,
    /// The element's own text (entities decoded), all pieces joined.
    pub text: String,
    /// 1-based line of the `<` that opens it.
    pub line: usize,
}

impl Element {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    pub fn children_named<'s>(&'s self, name: &'s str) -> impl Iterator<Item = &'s Element> {
        self.children.iter().filter(move |c| c.name == name)
    }
}

/// What is wrong with the XML, and on which line.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct XmlError {
    pub line: usize,
    pub message: String,
}

struct Lines(Vec<usize>);

impl Lines {
    fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|&(_, c)| c == b'\n')
                .map(|(i, _)| i + 1),
        );
        Lines(starts)
    }
    fn of(&self, byte: usize) -> usize {
        self.0.partition_point(|&s| s <= byte)
    }
}

fn local(name: &str) -> &str {
    name.rsplit_once(':').map_or(name, |(_, l)| l)
}

fn is_name_char(c: char) -> bool {
    c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | ':')
}

/// Decodes the entities of a text or attribute value.
/// `start`: the byte offset of `raw` in the document, for the line of a bad entity.
fn decode(raw: &str, start: usize, lines: &Lines) -> Result<String, XmlError> {
    if !raw.contains('&') {
        return Ok(raw.to_string());
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(i) = rest.find('&') {
        let line = lines.of(start + (raw.len() - rest.len()) + i);
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        let Some(end) = after.find(';') else {
            return Err(XmlError {
                line,
                message: "an '&' starts no entity (write &amp; for a literal '&')".into(),
            });
        };
        let name = &after[..end];
        let c = match name {
            "lt" => Some('<'),
            "gt" => Some('>'),
            "amp" => Some('&'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => name
                .strip_prefix("#x")
                .or_else(|| name.strip_prefix("#X"))
                .map(|h| u32::from_str_radix(h, 16))
                .or_else(|| name.strip_prefix('#').map(str::parse::<u32>))
                .and_then(Result::ok)
                .and_then(char::from_u32),
        };
        match c {
            Some(c) => out.push(c),
            None => {
                return Err(XmlError {
                    line,
                    message: format!("unknown entity '&{name};'"),
                });
            }
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Parses a whole document into its root element.
pub(crate) fn parse(text: &str) -> Result<Element, XmlError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines = Lines::new(text);
    let err = |at: usize, message: String| XmlError {
        line: lines.of(at),
        message,
    };
    let mut stack: Vec<(Element, String)> = Vec::new();
    let mut root: Option<Element> = None;
    let mut pos = 0;
    let bytes = text.as_bytes();
    while pos < text.len() {
        let rest = &text[pos..];
        if !rest.starts_with('<') {
            let end = rest.find('<').map_or(text.len(), |i| pos + i);
            let raw = &text[pos..end];
            match stack.last_mut() {
                Some((e, _)) => e.text.push_str(&decode(raw, pos, &lines)?),
                None if raw.trim().is_empty() => {}
                None => {
                    return Err(err(
                        pos + (raw.len() - raw.trim_start().len()),
                        "text outside the root element".into(),
                    ));
                }
            }
            pos = end;
            continue;
        }
        let skip_to = |open: &str, close: &str, what: &str| {
            rest.find(close)
                .map(|i| pos + i + close.len())
                .ok_or_else(|| err(pos, format!("{what} '{open}' is never closed by '{close}'")))
        };
        if rest.starts_with("<!--") {
            pos = skip_to("<!--", "-->", "the comment")?;
        } else if rest.starts_with("<![CDATA[") {
            let end = skip_to("<![CDATA[", "]]>", "the CDATA section")?;
            let inner = &text[pos + 9..end - 3];
            match stack.last_mut() {
                Some((e, _)) => e.text.push_str(inner),
                None => return Err(err(pos, "CDATA outside the root element".into())),
            }
            pos = end;
        } else if rest.starts_with("<?") {
            pos = skip_to("<?", "?>", "the processing instruction")?;
        } else if rest.starts_with("<!") {
            // A DOCTYPE, with or without an internal subset.
            let gt = rest.find('>');
            let bracket = rest.find('[');
            pos = match (bracket, gt) {
                (Some(b), Some(g)) if b < g => skip_to("<!DOCTYPE [", "]>", "the DOCTYPE")?,
                (_, Some(g)) => pos + g + 1,
                (_, None) => return Err(err(pos, "'<!' is never closed by '>'".into())),
            };
        } else if let Some(after) = rest.strip_prefix("</") {
            let Some(gt) = after.find('>') else {
                return Err(err(pos, "the end tag is never closed by '>'".into()));
            };
            let name = after[..gt].trim();
            match stack.pop() {
                Some((e, full)) if full == name => match stack.last_mut() {
                    Some((parent, _)) => parent.children.push(e),
                    None => root = Some(e),
                },
                Some((e, full)) => {
                    return Err(err(
                        pos,
                        format!("</{name}> closes <{full}>, which opened on line {}", e.line),
                    ));
                }
                None => return Err(err(pos, format!("</{name}> closes nothing"))),
            }
            pos += 2 + gt + 1;
        } else {
            if root.is_some() && stack.is_empty() {
                return Err(err(
                    pos,
                    "a second root element: an XML file has one".into(),
                ));
            }
            let line = lines.of(pos);
            let mut i = pos + 1;
            let name_end = text[i..]
                .find(|c: char| !is_name_char(c))
                .map_or(text.len(), |k| i + k);
            let full = text[i..name_end].to_string();
            if full.is_empty() {
                return Err(err(pos, "a '<' that starts no tag (write &lt;)".into()));
            }
            i = name_end;
            let mut attrs = Vec::new();
            let closed = loop {
                while i < text.len() && bytes[i].is_ascii_whitespace() {
                    i += 1;
                }
                let r = &text[i..];
                if r.starts_with("/>") {
                    i += 2;
                    break true;
                }
                if r.starts_with('>') {
                    i += 1;
                    break false;
                }
                if r.is_empty() {
                    return Err(err(pos, format!("the tag <{full}> is never closed by '>'")));
                }
                let an_end = r.find(|c: char| !is_name_char(c)).unwrap_or(r.len());
                if an_end == 0 {
                    let c = r.chars().next().unwrap_or(' ');
                    return Err(err(i, format!("unexpected '{c}' in the tag <{full}>")));
                }
                let an = r[..an_end].to_string();
                i += an_end;
                while i < text.len() && bytes[i].is_ascii_whitespace() {
                    i += 1;
                }
                if bytes.get(i) != Some(&b'=') {
                    return Err(err(i, format!("attribute '{an}' of <{full}> has no value")));
                }
                i += 1;
                while i < text.len() && bytes[i].is_ascii_whitespace() {
                    i += 1;
                }
                let quote = match bytes.get(i) {
                    Some(&q @ (b'"' | b'\'')) => q as char,
                    _ => {
                        return Err(err(
                            i,
                            format!("the value of attribute '{an}' of <{full}> is not quoted"),
                        ));
                    }
                };
                let Some(close) = text[i + 1..].find(quote) else {
                    return Err(err(
                        i,
                        format!("the value of attribute '{an}' is never closed"),
                    ));
                };
                let v = decode(&text[i + 1..i + 1 + close], i + 1, &lines)?;
                attrs.push((local(&an).to_string(), v));
                i += close + 2;
            };
            let e = Element {
                name: local(&full).to_string(),
                attrs,
                children: Vec::new(),
                text: String::new(),
                line,
            };
            if closed {
                match stack.last_mut() {
                    Some((parent, _)) => parent.children.push(e),
                    None => root = Some(e),
                }
            } else {
                // Real GPX nests a handful of levels; a limit keeps a hostile file from
                // exhausting the stack (here and when the tree is dropped).
                if stack.len() >= MAX_DEPTH {
                    return Err(XmlError {
                        line,
                        message: format!(
                            "elements are nested more than {MAX_DEPTH} deep; this is no GPX file"
                        ),
                    });
                }
                stack.push((e, full));
            }
            pos = i;
        }
    }
    if let Some((e, full)) = stack.pop() {
        return Err(XmlError {
            line: e.line,
            message: format!("<{full}> is never closed (the file ends first)"),
        });
    }
    root.ok_or(XmlError {
        line: 1,
        message: "the file holds no XML element".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_with_lines_entities_and_prefixes() {
        let doc = "<?xml version=\"1.0\"?>\n<!-- a\ncomment -->\n<g:gpx a='1' b = \"x&amp;y\">\n \
                   <trk><name>A &lt;1&gt; &#x41;&#66;</name>\n<x/>\n<![CDATA[<raw>]]></trk>\n</g:gpx>\n";
        let root = parse(doc).unwrap();
        assert_eq!(root.name, "gpx");
        assert_eq!(root.line, 4);
        assert_eq!(root.attr("b"), Some("x&y"));
        let trk = root.child("trk").unwrap();
        assert_eq!(trk.line, 5);
        assert_eq!(trk.child("name").unwrap().text, "A <1> AB");
        assert_eq!(trk.child("x").unwrap().line, 6);
        assert!(trk.text.contains("<raw>"));
    }

    #[test]
    fn errors_have_lines() {
        let e = parse("<a>\n<b>\n</a>").unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(e.message, "</a> closes <b>, which opened on line 2");
        let e = parse("<a>\n<b>").unwrap_err();
        assert_eq!(
            (e.line, e.message.as_str()),
            (2, "<b> is never closed (the file ends first)")
        );
        let e = parse("<a>\n&bogus;</a>").unwrap_err();
        assert_eq!(e.line, 2);
        let e = parse("<a x=1/>").unwrap_err();
        assert!(e.message.contains("not quoted"), "{e:?}");
        assert!(parse("").is_err());
        assert!(parse("<a/><b/>").is_err());
        assert!(parse("hello").is_err());
    }
}
