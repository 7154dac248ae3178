//! Errors of the fact database: every one names where it is and what was expected.

use std::fmt;

/// A position and a sentence: what was found and what was expected there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Located {
    /// The file's name (`<query>` for text given inline).
    pub filename: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What was found and what was expected.
    pub message: String,
    /// The byte range in the source, for a caret excerpt.
    pub span: alfa::source::Span,
    /// The text of the line the error is on, so that a query given inline is named by its text.
    pub excerpt: String,
}

impl fmt::Display for Located {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.filename, self.line, self.column, self.message
        )?;
        let excerpt: String = self.excerpt.trim().chars().take(100).collect();
        if !excerpt.is_empty() {
            write!(f, " (in `{excerpt}`, column {})", self.column)?;
        }
        Ok(())
    }
}

/// Why a fact or a query was refused. Never a panic.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FactError {
    /// The text is not well-formed S-expressions (parentheses, strings, tokens).
    Syntax(Box<Located>),
    /// A form has the wrong shape: a missing argument, a list where an atom belongs, an
    /// unknown operator's arguments.
    BadForm(Box<Located>),
    /// A fact is not ground: it holds a variable.
    NotGround(Box<Located>),
    /// A fact uses a predicate reserved for the query language (`and`, `not`, `count`, ...).
    Reserved(Box<Located>),
    /// A variable is used where nothing has bound it, or is bound in only some solutions.
    Unbound(Box<Located>),
    /// A term given as a value rather than as text is not a fact (no position to name).
    BadTerm(String),
}

impl FactError {
    /// The stable snake_case code of the error.
    pub fn code(&self) -> &'static str {
        match self {
            FactError::Syntax(_) => "syntax",
            FactError::BadForm(_) => "bad_form",
            FactError::NotGround(_) => "not_ground",
            FactError::Reserved(_) => "reserved_predicate",
            FactError::Unbound(_) => "unbound_variable",
            FactError::BadTerm(_) => "bad_term",
        }
    }

    /// Where the error is, when it came from text.
    pub fn location(&self) -> Option<&Located> {
        match self {
            FactError::Syntax(l)
            | FactError::BadForm(l)
            | FactError::NotGround(l)
            | FactError::Reserved(l)
            | FactError::Unbound(l) => Some(l),
            FactError::BadTerm(_) => None,
        }
    }

    /// The sentence without the position.
    pub fn message(&self) -> &str {
        match self {
            FactError::BadTerm(m) => m,
            other => other.location().map_or("", |l| l.message.as_str()),
        }
    }
}

impl fmt::Display for FactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location() {
            Some(l) => write!(f, "{l}"),
            None => write!(f, "{}", self.message()),
        }
    }
}

impl std::error::Error for FactError {}

/// Reads `text` with ALFA's reader; a reader error becomes [`FactError::Syntax`] at its position.
pub(crate) fn read_forms(
    text: &str,
    filename: &str,
) -> Result<(alfa::source::SourceMap, Vec<alfa::sexp::Sexp>), FactError> {
    let mut sources = alfa::source::SourceMap::default();
    let file = sources.add(filename, text);
    match alfa::reader::read(file, text) {
        Ok(forms) => Ok((sources, forms)),
        Err(diagnostics) => {
            let (span, message) = diagnostics
                .first()
                .map(|d| (d.span, d.message.clone()))
                .unwrap_or_default();
            Err(FactError::Syntax(at(&sources, span, message)))
        }
    }
}

/// A boxed position for an error at `span`.
pub(crate) fn at(
    sources: &alfa::source::SourceMap,
    span: alfa::source::Span,
    message: impl Into<String>,
) -> Box<Located> {
    let loc = sources.locate(span);
    let excerpt = if sources.is_empty() {
        String::new()
    } else {
        sources.line_text(span)
    };
    Box::new(Located {
        filename: loc.filename,
        line: loc.line,
        column: loc.column,
        message: message.into(),
        span,
        excerpt,
    })
}
