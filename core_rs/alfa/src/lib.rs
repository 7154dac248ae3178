//! ALFA, the dataflow language of the ATLANTIS control layer (Gat 1991, chapter 3).
//!
//! The passes run in this order, one file each: [`reader`] (text to S-expressions),
//! [`expand`] (includes and macros), [`check`] (names and types, to the typed [`ast`]),
//! [`lower`] (to the straight-line [`ir`]), [`schedule`] (reorders it for speed), and
//! [`runtime`] (one instance, stepped by cycles).
//! [`report`] describes a compiled program; [`error`] holds the diagnostics.
#![warn(missing_docs)]

pub mod ast;
pub mod c_backend;
pub mod check;
pub mod error;
pub mod expand;
pub mod interp;
pub mod ir;
pub mod lower;
pub mod names;
pub mod reader;
pub mod report;
pub mod runtime;
pub mod schedule;
pub mod sexp;
pub mod source;

use error::{CompileError, Diagnostic};
use source::SourceMap;
use std::path::Path;
use std::sync::Arc;

/// The prelude every program gets: the timer and assertion types of the thesis.
pub const PRELUDE: &str = include_str!("prelude.alfa");

/// Options of one compilation, passed as a value.
#[derive(Clone, Debug)]
pub struct CompileOptions {
    /// Whether to load the prelude (timers and assertions).
    pub prelude: bool,
}

impl Default for CompileOptions {
    fn default() -> Self {
        CompileOptions { prelude: true }
    }
}

/// A compiled program: every intermediate form, for dumps, and the lowered code.
#[derive(Debug)]
pub struct Compiled {
    /// The main file's name.
    pub filename: String,
    /// The forms as read (includes spliced in, prelude left out).
    pub read: Vec<sexp::Sexp>,
    /// The forms after macro expansion (prelude left out).
    pub expanded: Vec<sexp::Sexp>,
    /// The checked program.
    pub program: ast::Program,
    /// The lowered program.
    pub lowered: Arc<ir::Lowered>,
    /// Name tables for runtimes.
    pub symbols: Arc<runtime::Symbols>,
    /// Every file the compilation read, to place the errors of later passes (the C back end).
    pub sources: SourceMap,
}

/// The passes a user can look at the program after.
pub const STAGES: &[&str] = &["read", "expand", "lower"];

impl Compiled {
    /// A fresh runtime instance.
    pub fn instantiate(&self) -> runtime::Runtime {
        runtime::Runtime::new(self.lowered.clone(), self.symbols.clone())
    }

    /// The report of the program.
    pub fn report(&self) -> report::Report {
        report::report(&self.filename, &self.program, &self.lowered)
    }

    /// Runs the reference interpreter with the calling convention of [`runtime::Runtime::run`];
    /// slow, for checking the compiler, never for control.
    pub fn reference_run(
        &self,
        inputs: &[(usize, &[f64])],
        times: &[f64],
        outputs: &mut [(usize, Vec<f64>)],
    ) {
        let mut r = interp::Reference::new(&self.program);
        for (k, &now) in times.iter().enumerate() {
            for &(i, data) in inputs {
                let n = self.program.channels[i].ty.slots();
                r.set(i, &data[k * n..(k + 1) * n]);
            }
            r.step(now);
            for (i, buf) in outputs.iter_mut() {
                buf.extend_from_slice(&r.outputs[*i]);
            }
        }
    }

    /// The program as one freestanding C99 file and its header ([`c_backend`]); the prefix of
    /// the C names defaults to the file's stem. A refusal carries where in the source it points.
    pub fn to_c(
        &self,
        prefix: Option<&str>,
    ) -> Result<c_backend::CProgram, (c_backend::CError, Option<source::Location>)> {
        let prefix =
            prefix.map_or_else(|| c_backend::default_prefix(&self.filename), str::to_string);
        let options = c_backend::COptions { prefix };
        c_backend::to_c(&self.program, &self.lowered, &options).map_err(|e| {
            let at = e.span().map(|s| self.sources.locate(s));
            (e, at)
        })
    }

    /// The program after a pass, as text; `None` for an unknown stage.
    pub fn dump(&self, stage: &str) -> Option<String> {
        match stage {
            "read" => Some(sexp::print_program(&self.read)),
            "expand" => Some(sexp::print_program(&self.expanded)),
            "lower" => Some(listing(&self.lowered)),
            _ => None,
        }
    }
}

fn listing(l: &ir::Lowered) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "; memory: {} slots; clock in slot {}",
        l.memory.len(),
        l.clock
    );
    for c in &l.channels {
        let _ = writeln!(
            out,
            "; channel {} ({}, {}) -> slot {}",
            c.name, c.kind, c.ty, c.out
        );
    }
    for s in &l.state_vars {
        let _ = writeln!(out, "; state {} ({}) -> slot {}", s.name, s.ty, s.slot);
    }
    for u in &l.units {
        let what = if u.module.is_some() {
            "module"
        } else {
            "computed"
        };
        let _ = writeln!(out, "{what} {}:", u.name);
        for i in &l.code[u.code.clone()] {
            let _ = writeln!(out, "  {i:?}");
        }
    }
    let _ = writeln!(out, "updates:");
    for u in &l.updates {
        let _ = writeln!(out, "  {u:?}");
    }
    out
}

/// Compiles ALFA source text. Includes resolve against `base_dir`.
pub fn compile(
    source: &str,
    filename: &str,
    base_dir: &Path,
    options: &CompileOptions,
) -> Result<Compiled, CompileError> {
    let mut sources = SourceMap::default();
    let mut diagnostics: Vec<Diagnostic> = Vec::new();
    let mut forms = Vec::new();
    if options.prelude {
        let prelude_file = sources.add("<prelude>", PRELUDE);
        forms = reader::read(prelude_file, PRELUDE).expect("the prelude reads");
    }
    let prelude_len = forms.len();
    let read =
        expand::read_with_includes(&mut sources, filename, source, base_dir, &mut diagnostics);
    forms.extend(read.iter().cloned());
    let fail = |diagnostics: Vec<Diagnostic>, sources: SourceMap| {
        Err(CompileError {
            diagnostics,
            sources,
        })
    };
    if !diagnostics.is_empty() {
        return fail(diagnostics, sources);
    }
    let expanded_all = expand::expand(forms, &mut diagnostics);
    if !diagnostics.is_empty() {
        return fail(diagnostics, sources);
    }
    let program = check::check(&expanded_all, &mut diagnostics);
    if !diagnostics.is_empty() {
        return fail(diagnostics, sources);
    }
    let lowered = lower::lower(&program);
    debug_assert!(lowered.validate());
    let symbols = Arc::new(runtime::Symbols::new(&lowered));
    let expanded = expanded_all.into_iter().skip(prelude_len).collect();
    Ok(Compiled {
        filename: filename.to_string(),
        read,
        expanded,
        program,
        lowered: Arc::new(lowered),
        symbols,
        sources,
    })
}

/// Reads a program in canonical form, for `format` and round-trip tests.
pub fn format_source(source: &str, filename: &str) -> Result<String, CompileError> {
    let mut sources = SourceMap::default();
    let file = sources.add(filename, source);
    match reader::read(file, source) {
        Ok(forms) => Ok(sexp::print_program(&forms)),
        Err(diagnostics) => Err(CompileError {
            diagnostics,
            sources,
        }),
    }
}
