//! A byte cursor shared by every reader: whitespace tokens with line tracking for text
//! formats, fixed-size little/big-endian reads for binary ones, and errors that name the
//! file and the line or byte offset.

use crate::error::{Error, Location, Result};
use std::path::Path;
use std::str::FromStr;

/// Reading position in one file's bytes.
pub(crate) struct Cursor<'a> {
    path: &'a Path,
    data: &'a [u8],
    pos: usize,
    /// 1-based line of the current position.
    line: usize,
    /// 1-based line of the last token or line read (used in errors).
    tok_line: usize,
    /// Comment character: from it to the end of the line is skipped by [`Cursor::token`].
    comment: Option<u8>,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `data`, which was read from `path`.
    pub fn new(path: &'a Path, data: &'a [u8]) -> Self {
        Cursor {
            path,
            data,
            pos: 0,
            line: 1,
            tok_line: 1,
            comment: None,
        }
    }

    /// Skip from `c` to the end of the line when reading tokens.
    pub fn with_comment(mut self, c: u8) -> Self {
        self.comment = Some(c);
        self
    }

    /// Current byte offset.
    pub fn pos(&self) -> usize {
        self.pos
    }

    /// True when every byte has been consumed.
    pub fn at_end(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// An error at the current line.
    pub fn err(&self, msg: impl Into<String>) -> Error {
        Error::mesh(self.path, Some(Location::Line(self.tok_line)), msg)
    }

    /// An error at byte offset `at`.
    pub fn err_at_byte(&self, at: usize, msg: impl Into<String>) -> Error {
        Error::mesh(self.path, Some(Location::Byte(at)), msg)
    }

    fn skip_space(&mut self) {
        while self.pos < self.data.len() {
            let b = self.data[self.pos];
            if b == b'\n' {
                self.line += 1;
                self.pos += 1;
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else if Some(b) == self.comment {
                while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
                    self.pos += 1;
                }
            } else {
                break;
            }
        }
    }

    /// Next whitespace-separated token, or `None` at end of file.
    pub fn token(&mut self) -> Result<Option<&'a str>> {
        self.skip_space();
        if self.at_end() {
            return Ok(None);
        }
        let start = self.pos;
        self.tok_line = self.line;
        while self.pos < self.data.len()
            && !self.data[self.pos].is_ascii_whitespace()
            && Some(self.data[self.pos]) != self.comment
        {
            self.pos += 1;
        }
        std::str::from_utf8(&self.data[start..self.pos])
            .map(Some)
            .map_err(|_| self.err("expected text, found non-UTF-8 bytes"))
    }

    /// Next token; end of file is an error saying `what` was expected.
    pub fn expect(&mut self, what: &str) -> Result<&'a str> {
        match self.token()? {
            Some(t) => Ok(t),
            None => Err(self.err(format!("unexpected end of file, expected {what}"))),
        }
    }

    /// Next token parsed as `T`; `what` names the field in errors.
    pub fn parse<T: FromStr>(&mut self, what: &str) -> Result<T> {
        let t = self.expect(what)?;
        t.parse::<T>()
            .map_err(|_| self.err(format!("expected {what}, found `{}`", clip(t))))
    }

    /// Next token as a finite `f64`.
    pub fn float(&mut self, what: &str) -> Result<f64> {
        let v: f64 = self.parse(what)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(format!("{what} is {v}, expected a finite number")))
        }
    }

    /// Next token as an index/count `>= 0` (negative values get a clear message).
    pub fn count(&mut self, what: &str) -> Result<usize> {
        let t = self.expect(what)?;
        match t.parse::<i64>() {
            Ok(v) if v >= 0 => {
                usize::try_from(v).map_err(|_| self.err(format!("{what} = {v} is too large")))
            }
            Ok(v) => Err(self.err(format!("{what} = {v}, expected a non-negative integer"))),
            Err(_) => Err(self.err(format!("expected {what} (an integer), found `{}`", clip(t)))),
        }
    }

    /// Next token, which must equal `word` (case-insensitive).
    pub fn keyword(&mut self, word: &str) -> Result<()> {
        let t = self.expect(word)?;
        if t.eq_ignore_ascii_case(word) {
            Ok(())
        } else {
            Err(self.err(format!("expected `{word}`, found `{}`", clip(t))))
        }
    }

    /// The rest of the current line (without the newline), consuming it.
    pub fn rest_of_line(&mut self) -> Result<&'a str> {
        let start = self.pos;
        self.tok_line = self.line;
        while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
            self.pos += 1;
        }
        let s = &self.data[start..self.pos];
        if self.pos < self.data.len() {
            self.pos += 1;
            self.line += 1;
        }
        std::str::from_utf8(s)
            .map(|s| s.trim_end_matches('\r'))
            .map_err(|_| self.err("expected text, found non-UTF-8 bytes"))
    }

    /// Next line (as [`Cursor::rest_of_line`]); `None` at end of file.
    pub fn next_line(&mut self) -> Result<Option<&'a str>> {
        if self.at_end() {
            return Ok(None);
        }
        self.rest_of_line().map(Some)
    }

    /// Skip to just after the next newline (used before binary sections).
    pub fn skip_line(&mut self) {
        while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
            self.pos += 1;
        }
        if self.pos < self.data.len() {
            self.pos += 1;
            self.line += 1;
        }
    }

    /// The next `n` raw bytes; `what` names them in the truncation error.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(self.err_at_byte(
                self.pos,
                format!(
                    "file truncated: expected {n} bytes of {what}, {} left",
                    self.data.len() - self.pos
                ),
            )),
        }
    }

    /// Remaining bytes from the current position.
    pub fn rest(&self) -> &'a [u8] {
        &self.data[self.pos.min(self.data.len())..]
    }

    /// Advance by `n` bytes (clamped to the end).
    pub fn advance(&mut self, n: usize) {
        self.pos = self.pos.saturating_add(n).min(self.data.len());
    }
}

/// Binary scalar reads (little endian unless `big` is set).
macro_rules! binary_reader {
    ($name:ident, $t:ty, $n:expr) => {
        impl<'a> Cursor<'a> {
            /// Read one binary value.
            pub fn $name(&mut self, big: bool, what: &str) -> Result<$t> {
                let b = self.take($n, what)?;
                let mut a = [0u8; $n];
                a.copy_from_slice(b);
                Ok(if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                })
            }
        }
    };
}
binary_reader!(i32_bin, i32, 4);
binary_reader!(u32_bin, u32, 4);
binary_reader!(u64_bin, u64, 8);
binary_reader!(f32_bin, f32, 4);
binary_reader!(f64_bin, f64, 8);

/// At most 40 characters of `s` for an error message.
pub(crate) fn clip(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(40).collect();
        t.push('…');
        t
    }
}

/// Up to ten ids joined for a message, with "…" when there are more.
pub(crate) fn list_ids(ids: &[usize]) -> String {
    let mut s: Vec<String> = ids.iter().take(10).map(|i| i.to_string()).collect();
    if ids.len() > 10 {
        s.push(format!("… ({} in all)", ids.len()));
    }
    s.join(", ")
}
