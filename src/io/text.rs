//! Line-by-line reading for the text formats: line numbers and byte
//! offsets kept, lines capped in length (a file without newlines cannot make
//! a reader allocate without bound), fast skipping of whole lines for the
//! trajectory indexers, and errors that name the file, frame and line.

use std::io::{BufRead, Read};
use std::path::Path;

use crate::Error;

/// The longest line any text reader accepts.
pub const MAX_LINE: usize = 1 << 20;

/// A parse error at a place in a file.
pub fn parse_error(path: &Path, frame: Option<usize>, line: Option<u64>, msg: &str) -> Error {
    let mut at = path.display().to_string();
    if let Some(f) = frame {
        at += &format!(": frame {f}");
    }
    if let Some(l) = line {
        at += &format!(", line {l}");
    }
    Error::invalid(format!("{at}: {msg}"))
}

/// The outcome of reading past one frame.
pub enum Scan {
    /// A whole frame.
    Frame,
    /// No more frames (only blank lines were left).
    End,
    /// The input ends part way through a frame: why.
    Truncated(String),
}

/// The message for a frame the file ends inside: which, where it starts,
/// what is missing, and that the frames before it are whole.
pub fn truncated(path: &Path, frame: usize, line: u64, what: &str) -> String {
    format!(
        "{}: frame {frame} (from line {line}) is truncated: {what}; the frames before it are complete",
        path.display()
    )
}

/// An I/O error reading `path`.
pub fn io_error(path: &Path, source: std::io::Error) -> Error {
    use std::io::ErrorKind;
    // What to do, for the failures a long run meets.
    let advice = match (source.kind(), source.raw_os_error()) {
        (ErrorKind::StorageFull, _) | (_, Some(28)) => Some(
            "the disk is full: free space or write elsewhere (files finished before this one \
             are kept; a checkpoint is replaced only once its successor is complete)",
        ),
        (ErrorKind::FileTooLarge, _) | (_, Some(27)) => Some(
            "the file is over the size limit (ulimit -f, or the file system's): raise it, or \
             write less (a larger --save-every)",
        ),
        (_, Some(5)) => Some("the device reported an I/O error: check the disk"),
        (_, Some(122)) => Some("the disk quota is exceeded: free space or write elsewhere"),
        _ => None,
    };
    let source = match advice {
        Some(a) => std::io::Error::new(source.kind(), format!("{source}; {a}")),
        None => source,
    };
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Lines of a reader, with their numbers (from 1) and byte offsets.
pub struct Lines<R> {
    inner: R,
    buf: Vec<u8>,
    /// Number of the line last returned (0 before the first).
    pub line: u64,
    /// Byte offset of the next unread byte.
    pub offset: u64,
}

/// What went wrong reading one line.
#[derive(Debug)]
pub enum LineErrorKind {
    Io(std::io::Error),
    TooLong,
    NotUtf8,
}

/// A line that could not be read, and its number.
#[derive(Debug)]
pub struct LineError {
    pub kind: LineErrorKind,
    pub line: u64,
}

impl LineError {
    /// As an error at `path`, frame `frame`.
    pub fn at(self, path: &Path, frame: Option<usize>) -> Error {
        let line = self.line;
        match self.kind {
            LineErrorKind::Io(e) => io_error(path, e),
            LineErrorKind::TooLong => parse_error(
                path,
                frame,
                Some(line),
                &format!("line longer than {MAX_LINE} bytes: is this a text particle file?"),
            ),
            LineErrorKind::NotUtf8 => parse_error(
                path,
                frame,
                Some(line),
                "not text (invalid UTF-8): is this a binary file, or the wrong --format?",
            ),
        }
    }
}

impl<R: BufRead> Lines<R> {
    /// Lines of `inner`, which starts at byte `offset`, line `line + 1`.
    pub fn new(inner: R, offset: u64, line: u64) -> Self {
        Lines {
            inner,
            buf: Vec::new(),
            line,
            offset,
        }
    }

    fn fail(&self, kind: LineErrorKind) -> LineError {
        LineError {
            kind,
            line: self.line + 1,
        }
    }

    /// The next line, without its `\n` / `\r\n`, and its number; `None`
    /// at the end of the input.
    pub fn next_line(&mut self) -> Result<Option<(u64, &str)>, LineError> {
        self.buf.clear();
        let mut ended = false;
        loop {
            let chunk = match self.inner.fill_buf() {
                Ok(c) => c,
                Err(e) => return Err(self.fail(LineErrorKind::Io(e))),
            };
            if chunk.is_empty() {
                break;
            }
            let (take, done) = match memchr::memchr(b'\n', chunk) {
                Some(i) => (i + 1, true),
                None => (chunk.len(), false),
            };
            if self.buf.len() + take > MAX_LINE + 2 {
                return Err(self.fail(LineErrorKind::TooLong));
            }
            self.buf.extend_from_slice(&chunk[..take]);
            self.inner.consume(take);
            self.offset += take as u64;
            if done {
                ended = true;
                break;
            }
        }
        if self.buf.is_empty() && !ended {
            return Ok(None);
        }
        self.line += 1;
        if self.buf.last() == Some(&b'\n') {
            self.buf.pop();
        }
        if self.buf.last() == Some(&b'\r') {
            self.buf.pop();
        }
        let line = self.line;
        match std::str::from_utf8(&self.buf) {
            Ok(s) => Ok(Some((line, s))),
            Err(_) => Err(LineError {
                kind: LineErrorKind::NotUtf8,
                line,
            }),
        }
    }

    /// Skips `n` whole lines; returns how many there were (fewer at the end
    /// of the input). A final line without a newline counts.
    pub fn skip_lines(&mut self, n: u64) -> Result<u64, LineError> {
        let mut skipped = 0;
        let mut partial = false;
        while skipped < n {
            let chunk = match self.inner.fill_buf() {
                Ok(c) => c,
                Err(e) => {
                    return Err(LineError {
                        kind: LineErrorKind::Io(e),
                        line: self.line + 1,
                    });
                }
            };
            if chunk.is_empty() {
                if partial {
                    skipped += 1;
                    self.line += 1;
                }
                break;
            }
            let want = (n - skipped) as usize;
            let mut used = chunk.len();
            let mut found = 0;
            for i in memchr::memchr_iter(b'\n', chunk) {
                found += 1;
                if found == want {
                    used = i + 1;
                    break;
                }
            }
            partial = used > 0 && chunk[used - 1] != b'\n';
            self.inner.consume(used);
            self.offset += used as u64;
            skipped += found as u64;
            self.line += found as u64;
        }
        Ok(skipped)
    }

    /// Reads `n` whole lines as raw bytes, newlines included; returns them
    /// and how many lines there were (fewer at the end of the input). The
    /// buffer grows with what is read, never with `n`, and no line may pass
    /// [`MAX_LINE`].
    pub fn take_lines(&mut self, n: u64) -> Result<(Vec<u8>, u64), LineError> {
        let mut out = Vec::new();
        let mut got = 0u64;
        let mut since_newline = 0usize;
        while got < n {
            let chunk = match self.inner.fill_buf() {
                Ok(c) => c,
                Err(e) => return Err(self.fail(LineErrorKind::Io(e))),
            };
            if chunk.is_empty() {
                if since_newline > 0 {
                    got += 1;
                    self.line += 1;
                }
                break;
            }
            let want = (n - got) as usize;
            let mut used = chunk.len();
            let mut found = 0;
            let mut last_newline = None;
            for i in memchr::memchr_iter(b'\n', chunk) {
                found += 1;
                last_newline = Some(i);
                if found == want {
                    used = i + 1;
                    break;
                }
            }
            since_newline = match last_newline {
                Some(i) => used - (i + 1),
                None => since_newline + used,
            };
            if since_newline > MAX_LINE + 2 {
                return Err(self.fail(LineErrorKind::TooLong));
            }
            out.extend_from_slice(&chunk[..used]);
            self.inner.consume(used);
            self.offset += used as u64;
            got += found as u64;
            self.line += found as u64;
        }
        Ok((out, got))
    }

    /// The wrapped reader.
    pub fn into_inner(self) -> R {
        self.inner
    }
}

/// A name as one CSV field: quoted when it holds a comma, a quote or a
/// line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Splits a line into white-space separated fields.
pub fn fields(line: &str) -> std::str::SplitAsciiWhitespace<'_> {
    line.split_ascii_whitespace()
}

/// Parses a number field, with a message naming the column on failure.
pub fn number(field: &str, column: &str) -> Result<f64, String> {
    field
        .parse::<f64>()
        .map_err(|_| format!("column {column} is {field:?}, not a number"))
}

/// Reads a whole small file as text (headers of series files, say), capped
/// at `limit` bytes.
pub fn read_capped(path: &Path, limit: u64) -> Result<String, Error> {
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let mut s = String::new();
    file.take(limit + 1)
        .read_to_string(&mut s)
        .map_err(|e| io_error(path, e))?;
    if s.len() as u64 > limit {
        return Err(Error::invalid(format!(
            "{}: larger than {limit} bytes, too large for this kind of file",
            path.display()
        )));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_track_numbers_and_offsets() {
        let text = b"a\r\nbb\n\nccc";
        let mut l = Lines::new(&text[..], 0, 0);
        assert_eq!(l.next_line().unwrap(), Some((1, "a")));
        assert_eq!((l.line, l.offset), (1, 3));
        assert_eq!(l.next_line().unwrap(), Some((2, "bb")));
        assert_eq!(l.next_line().unwrap(), Some((3, "")));
        assert_eq!(l.next_line().unwrap(), Some((4, "ccc")));
        assert_eq!(l.line, 4);
        assert_eq!(l.next_line().unwrap(), None);
    }

    #[test]
    fn skip_counts_lines_across_buffer_edges() {
        let text: Vec<u8> = (0..1000)
            .flat_map(|i| format!("{i}\n").into_bytes())
            .collect();
        let reader = std::io::BufReader::with_capacity(7, &text[..]);
        let mut l = Lines::new(reader, 0, 0);
        assert_eq!(l.skip_lines(500).unwrap(), 500);
        assert_eq!(l.next_line().unwrap().map(|(_, s)| s), Some("500"));
        assert_eq!(l.skip_lines(10_000).unwrap(), 499);
        assert_eq!(l.line, 1000);
        let mut l = Lines::new(&b"a\nb"[..], 0, 0);
        assert_eq!(
            l.skip_lines(5).unwrap(),
            2,
            "a last line without newline counts"
        );
    }

    #[test]
    fn take_lines_returns_whole_lines_across_buffer_edges() {
        let text: Vec<u8> = (0..100)
            .flat_map(|i| format!("{i} x\n").into_bytes())
            .collect();
        let reader = std::io::BufReader::with_capacity(5, &text[..]);
        let mut l = Lines::new(reader, 0, 0);
        let (block, n) = l.take_lines(10).unwrap();
        assert_eq!(n, 10);
        assert_eq!(block, text[..block.len()].to_vec());
        assert!(block.ends_with(b"9 x\n"));
        assert_eq!(l.next_line().unwrap(), Some((11, "10 x")));
        let (_, n) = l.take_lines(1000).unwrap();
        assert_eq!(n, 89);
        let mut l = Lines::new(&b"a\nb"[..], 0, 0);
        assert_eq!(l.take_lines(5).unwrap(), (b"a\nb".to_vec(), 2));
    }

    #[test]
    fn overlong_lines_are_refused() {
        let text = vec![b'x'; MAX_LINE + 10];
        let mut l = Lines::new(&text[..], 0, 0);
        assert!(matches!(
            l.next_line(),
            Err(LineError {
                kind: LineErrorKind::TooLong,
                ..
            })
        ));
    }
}
