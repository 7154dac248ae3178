//! Errors of world and robot files (with file, line and column) and of a simulation's wiring.

use std::fmt;

/// What went wrong with a world file, a robot file, or the binding of a program to a robot.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// A world or robot file that cannot be used.
    File {
        /// The file's name.
        filename: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What was found and what was expected.
        message: String,
        /// `world` or `robot`.
        what: &'static str,
    },
    /// A program that does not fit the robot (a sensor the robot lacks, a wrong type).
    Binding {
        /// What was wrong.
        message: String,
    },
}

impl SimError {
    /// An error at a byte offset of a file's text.
    pub fn at(
        what: &'static str,
        filename: &str,
        text: &str,
        offset: usize,
        message: impl Into<String>,
    ) -> SimError {
        let (line, column) = line_column(text, offset);
        SimError::File {
            filename: filename.to_string(),
            line,
            column,
            message: message.into(),
            what,
        }
    }
}

/// 1-based line and column of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..text.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::File {
                filename,
                line,
                column,
                message,
                ..
            } => write!(f, "{filename}:{line}:{column}: {message}"),
            SimError::Binding { message } => write!(f, "{message}"),
        }
    }
}

impl std::error::Error for SimError {}

/// Turns a TOML deserialisation error into a [`SimError`] with its position.
pub fn from_toml(what: &'static str, filename: &str, text: &str, e: &toml::de::Error) -> SimError {
    let offset = e.span().map_or(0, |s| s.start);
    let mut message = e.message().trim().to_string();
    // A wrong value is reported at the value: name its key too, as the line reads `key = value`.
    if let Some(key) = key_of_line(text, offset) {
        if !message.contains(&format!("`{key}`")) {
            message = format!("{key}: {message}");
        }
    }
    SimError::at(what, filename, text, offset, message)
}

/// The key a `key = value` line assigns, for the line holding `offset`, when the offset lies in
/// the value.
fn key_of_line(text: &str, offset: usize) -> Option<&str> {
    let offset = text.floor_char_boundary(offset.min(text.len()));
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line = &text[start..end];
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    let simple = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    (simple && offset > start + line.find('=')?).then_some(key)
}

/// The largest world or robot file read, in bytes: `/dev/zero` given as a world is refused after
/// this many instead of filling memory.
pub const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads a world or robot file: at most [`MAX_FILE_BYTES`] bytes of strict UTF-8. A missing or
/// unreadable file, an oversized one and a byte that is not UTF-8 (at its line and column) are
/// errors of the file's kind.
pub fn read_source(what: &'static str, path: &std::path::Path) -> Result<String, SimError> {
    use std::io::Read;
    let filename = path.display().to_string();
    let fail = |line: usize, column: usize, message: String| SimError::File {
        filename: filename.clone(),
        line,
        column,
        message,
        what,
    };
    let mut data = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut data))
        .map_err(|e| fail(1, 1, format!("cannot read: {e}")))?;
    if data.len() as u64 > MAX_FILE_BYTES {
        return Err(fail(
            1,
            1,
            format!("larger than {MAX_FILE_BYTES} bytes; expected a {what} file (TOML)"),
        ));
    }
    match String::from_utf8(data) {
        Ok(text) => Ok(text),
        Err(e) => {
            let bytes = e.as_bytes();
            let at = e.utf8_error().valid_up_to();
            let before = &bytes[..at];
            let line = before.iter().filter(|b| **b == b'\n').count() + 1;
            let line_start = before
                .iter()
                .rposition(|b| *b == b'\n')
                .map_or(0, |i| i + 1);
            let column = String::from_utf8_lossy(&before[line_start..])
                .chars()
                .count()
                + 1;
            Err(fail(
                line,
                column,
                format!(
                    "byte 0x{:02x} is not UTF-8; expected a UTF-8 text file",
                    bytes.get(at).copied().unwrap_or(0)
                ),
            ))
        }
    }
}
