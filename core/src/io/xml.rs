//! A minimal XML scanner for VTU headers: start/end tags with attributes, comments and
//! declarations skipped; errors name the line of the offending tag.

use crate::error::{Error, Location, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// The file being scanned, for error messages.
pub(crate) struct Ctx<'a> {
    /// File name used in errors.
    pub path: &'a Path,
    /// The whole file.
    pub data: &'a [u8],
}

impl Ctx<'_> {
    /// Error at byte `at`, reported as the line holding it.
    pub fn err(&self, at: usize, msg: impl Into<String>) -> Error {
        let at = at.min(self.data.len());
        let line = 1 + self.data[..at].iter().filter(|&&b| b == b'\n').count();
        Error::mesh(self.path, Some(Location::Line(line)), msg)
    }
    /// Error at byte offset `at`.
    pub fn err_byte(&self, at: usize, msg: impl Into<String>) -> Error {
        Error::mesh(self.path, Some(Location::Byte(at)), msg)
    }
}

/// One XML start tag.
pub(crate) struct Tag {
    pub name: String,
    pub attrs: BTreeMap<String, String>,
    /// Byte offset of `<`.
    pub at: usize,
    /// Byte offset just after `>`.
    pub end: usize,
    pub closing: bool,
    pub self_closing: bool,
}

pub(crate) fn find(hay: &[u8], from: usize, needle: &[u8]) -> Option<usize> {
    if from > hay.len() {
        return None;
    }
    hay[from..]
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|i| i + from)
}

/// Next tag at or after `pos` (skipping comments and `<?...?>`), or `None`.
pub(crate) fn next_tag(cx: &Ctx, limit: usize, mut pos: usize) -> Result<Option<Tag>> {
    let d = &cx.data[..limit];
    loop {
        let Some(lt) = d[pos.min(d.len())..]
            .iter()
            .position(|&b| b == b'<')
            .map(|i| i + pos)
        else {
            return Ok(None);
        };
        if d[lt..].starts_with(b"<!--") {
            pos = find(d, lt, b"-->").ok_or_else(|| cx.err(lt, "unterminated XML comment"))? + 3;
            continue;
        }
        if d[lt..].starts_with(b"<?") || d[lt..].starts_with(b"<!") {
            pos = find(d, lt, b">").ok_or_else(|| cx.err(lt, "unterminated XML declaration"))? + 1;
            continue;
        }
        let gt =
            find(d, lt, b">").ok_or_else(|| cx.err(lt, "unterminated XML tag, expected `>`"))?;
        let inner =
            std::str::from_utf8(&d[lt + 1..gt]).map_err(|_| cx.err(lt, "XML tag is not UTF-8"))?;
        let closing = inner.starts_with('/');
        let self_closing = inner.ends_with('/');
        let inner = inner.trim_start_matches('/').trim_end_matches('/');
        let name_end = inner
            .find(|c: char| c.is_whitespace())
            .unwrap_or(inner.len());
        let name = inner[..name_end].to_string();
        let mut attrs = BTreeMap::new();
        let mut rest = inner[name_end..].trim_start();
        while !rest.is_empty() {
            let eq = rest
                .find('=')
                .ok_or_else(|| cx.err(lt, format!("attribute without `=` in <{name}>")))?;
            let key = rest[..eq].trim().to_string();
            let after = rest[eq + 1..].trim_start();
            let q = after.chars().next().filter(|&c| c == '"' || c == '\'');
            let q = q.ok_or_else(|| {
                cx.err(lt, format!("attribute `{key}` of <{name}> is not quoted"))
            })?;
            let close = after[1..]
                .find(q)
                .ok_or_else(|| cx.err(lt, format!("unterminated attribute `{key}`")))?;
            attrs.insert(key, after[1..1 + close].to_string());
            rest = after[close + 2..].trim_start();
        }
        return Ok(Some(Tag {
            name,
            attrs,
            at: lt,
            end: gt + 1,
            closing,
            self_closing,
        }));
    }
}
