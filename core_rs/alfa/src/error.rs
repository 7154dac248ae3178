//! Diagnostics: one enum of stable codes, one message each, with the span they point at.

use crate::source::{SourceMap, Span};
use std::fmt;

/// The four families of compile errors, mirrored by the Python exception classes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The text is not a well-formed S-expression program.
    Syntax,
    /// A name is unknown or defined twice.
    Name,
    /// A value of one type is used where another is expected.
    Type,
    /// The program is well-formed and typed but breaks a rule of ALFA.
    Semantic,
}

/// Stable error codes: scripts and tests match on these, so they never change meaning.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorCode {
    /// A character that cannot start any token.
    UnexpectedChar,
    /// A list that is never closed.
    UnclosedList,
    /// A `)` with no list to close.
    UnexpectedClose,
    /// A string with no closing quote.
    UnterminatedString,
    /// A malformed number.
    BadNumber,
    /// A form whose shape is wrong (missing parts, wrong kinds of parts).
    BadForm,
    /// A name that refers to nothing.
    UnboundName,
    /// An operator that does not exist.
    UnknownOperator,
    /// A name defined twice.
    DuplicateDefinition,
    /// An included file could not be read.
    IncludeFailed,
    /// A value of the wrong type.
    TypeClash,
    /// The wrong number of arguments.
    Arity,
    /// A prioritized channel driven by a module it does not list.
    UnlistedDriver,
    /// A sensor, computed or parameter channel in a `DRIVE`.
    UndrivableChannel,
    /// `SET` of something that is not a state variable.
    NotSettable,
    /// A conditional expression without an else branch.
    MissingElse,
    /// Macro expansion nested too deeply (a runaway macro).
    MacroDepth,
    /// A macro template that cannot be expanded (bad unquote, wrong argument count).
    MacroError,
    /// A file that includes itself.
    RecursiveInclude,
    /// A constant was expected.
    NotConstant,
}

impl ErrorCode {
    /// The snake_case code shown to users.
    pub fn as_str(self) -> &'static str {
        use ErrorCode::*;
        match self {
            UnexpectedChar => "unexpected_char",
            UnclosedList => "unclosed_list",
            UnexpectedClose => "unexpected_close",
            UnterminatedString => "unterminated_string",
            BadNumber => "bad_number",
            BadForm => "bad_form",
            UnboundName => "unbound_name",
            UnknownOperator => "unknown_operator",
            DuplicateDefinition => "duplicate_definition",
            IncludeFailed => "include_failed",
            TypeClash => "type_clash",
            Arity => "arity",
            UnlistedDriver => "unlisted_driver",
            UndrivableChannel => "undrivable_channel",
            NotSettable => "not_settable",
            MissingElse => "missing_else",
            MacroDepth => "macro_depth",
            MacroError => "macro_error",
            RecursiveInclude => "recursive_include",
            NotConstant => "not_constant",
        }
    }

    /// Which family the code belongs to.
    pub fn kind(self) -> ErrorKind {
        use ErrorCode::*;
        match self {
            UnexpectedChar | UnclosedList | UnexpectedClose | UnterminatedString | BadNumber
            | BadForm => ErrorKind::Syntax,
            UnboundName | UnknownOperator | DuplicateDefinition | IncludeFailed => ErrorKind::Name,
            TypeClash | Arity => ErrorKind::Type,
            UnlistedDriver | UndrivableChannel | NotSettable | MissingElse | MacroDepth
            | MacroError | RecursiveInclude | NotConstant => ErrorKind::Semantic,
        }
    }
}

/// One compile error: what went wrong, where, and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// The stable code.
    pub code: ErrorCode,
    /// A sentence that says what was found and what was expected.
    pub message: String,
    /// Where it is.
    pub span: Span,
}

impl Diagnostic {
    /// A diagnostic at `span`.
    pub fn new(code: ErrorCode, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            message: message.into(),
            span,
        }
    }
}

/// All the diagnostics of a failed compilation, with the sources they point into.
#[derive(Debug, Clone)]
pub struct CompileError {
    /// At least one diagnostic, in source order of discovery.
    pub diagnostics: Vec<Diagnostic>,
    /// The files the spans refer to.
    pub sources: SourceMap,
}

impl CompileError {
    /// The first diagnostic, the one an exception reports.
    pub fn primary(&self) -> &Diagnostic {
        &self.diagnostics[0]
    }

    /// `file:line:column: error[code]: message`, then the source line in a numbered gutter and
    /// a caret under the column. This is the one rendering of a diagnostic: the command line
    /// prints it as it is.
    pub fn render(&self, d: &Diagnostic) -> String {
        let loc = self.sources.locate(d.span);
        let head = format!(
            "{}:{}:{}: error[{}]: {}",
            loc.filename,
            loc.line,
            loc.column,
            d.code.as_str(),
            d.message
        );
        let text = self.sources.line_text(d.span);
        if text.is_empty() && loc.column <= 1 {
            return head;
        }
        let gutter = loc.line.to_string();
        // Tabs stay tabs under the caret, so that it lines up however a terminal shows them.
        let pad: String = text
            .chars()
            .take(loc.column.saturating_sub(1))
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        format!(
            "{head}\n {gutter} | {text}\n {} | {pad}^",
            " ".repeat(gutter.len())
        )
    }
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self.primary();
        let loc = self.sources.locate(d.span);
        write!(
            f,
            "{}:{}:{}: {}",
            loc.filename, loc.line, loc.column, d.message
        )?;
        if self.diagnostics.len() > 1 {
            write!(f, " (and {} more)", self.diagnostics.len() - 1)?;
        }
        Ok(())
    }
}

impl std::error::Error for CompileError {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::{SourceMap, Span};

    fn rendered(text: &str, start: usize) -> String {
        let mut sources = SourceMap::default();
        let file = sources.add("prog.alfa", text);
        let d = Diagnostic::new(
            ErrorCode::UnboundName,
            Span::new(file, start, start + 1),
            "no channel named `x`",
        );
        let e = CompileError {
            diagnostics: vec![d],
            sources,
        };
        e.render(e.primary())
    }

    #[test]
    fn a_diagnostic_shows_its_line_in_a_gutter_with_a_caret() {
        let text = "(define-channel y :average)\n(define-module m (drive x 1.0))\n";
        let at = text.find("x 1.0").unwrap();
        assert_eq!(
            rendered(text, at),
            "prog.alfa:2:25: error[unbound_name]: no channel named `x`\n \
             2 | (define-module m (drive x 1.0))\n   \
             |                         ^"
        );
    }

    #[test]
    fn tabs_stay_tabs_under_the_caret() {
        let text = "\t(drive x 1.0)";
        let out = rendered(text, text.find('x').unwrap());
        assert!(
            out.ends_with(" 1 | \t(drive x 1.0)\n   | \t       ^"),
            "{out}"
        );
    }
}
