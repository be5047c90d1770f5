//! Size and safety limits of the source tree, so that it stays readable as it grows: no file of
//! the core over 700 lines, no function of the core over 120 lines, `Simulation::substep` (the
//! stage list) under 80 lines, `unsafe` only in the interpolation kernels (`grid/interp/`), and
//! the Python bindings (conversions only) under 700 lines in all.
//!
//! Function lengths come from a brace-depth scan of the source with comments, strings and
//! character literals blanked out: from the line of `fn name` to the line that closes its body.

use std::fs;
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 700;
const MAX_FN_LINES: usize = 120;
const MAX_SUBSTEP_LINES: usize = 79;
const MAX_BINDING_LINES: usize = 699;

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The source with comments, string and character literals replaced by spaces (newlines kept),
/// so that braces and words in them do not count.
fn code_only(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0usize;
            loop {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r' && (next == Some('"') || next == Some('#')) && !prev_is_ident(&c, i) {
            // Raw string r"…" or r#"…"#.
            let mut j = i + 1;
            while c.get(j) == Some(&'#') {
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let hashes = j - i - 1;
            j += 1;
            while j < c.len() && !(c[j] == '"' && (0..hashes).all(|h| c.get(j + 1 + h) == Some(&'#'))) {
                j += 1;
            }
            let end = (j + 1 + hashes).min(c.len());
            out.extend(c[i..end].iter().map(|&ch| blank(ch)));
            i = end;
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                let step = if c[i] == '\\' { 2 } else { 1 };
                for _ in 0..step.min(c.len() - i) {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' && is_char_literal(&c, i) {
            let mut j = i + 1;
            if c[j] == '\\' {
                j += 1;
            }
            j += 1;
            while j < c.len() && c[j] != '\'' {
                j += 1;
            }
            out.extend(c[i..=j].iter().map(|_| ' '));
            i = j + 1;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(c: &[char], i: usize) -> bool {
    i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_')
}

/// A `'` opening a character literal (`'x'`, `'\n'`), not a lifetime (`'a`).
fn is_char_literal(c: &[char], i: usize) -> bool {
    matches!((c.get(i + 1), c.get(i + 2)), (Some('\\'), _) | (Some(_), Some('\'')))
}

/// `(name, first line, line count)` of every function with a body.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let Some((at, name)) = fn_name(line) else { continue };
        let mut depth = 0i64;
        let mut opened = false;
        'scan: for (end, l) in lines.iter().enumerate().skip(start) {
            let from = if end == start { at } else { 0 };
            for ch in l[from..].chars() {
                match ch {
                    ';' if !opened => break 'scan,
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => {
                        depth -= 1;
                        if opened && depth == 0 {
                            out.push((name.clone(), start + 1, end - start + 1));
                            break 'scan;
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    out
}

/// Where the keyword `fn` followed by a name starts on a line, and the name.
fn fn_name(line: &str) -> Option<(usize, String)> {
    for (at, _) in line.match_indices("fn ") {
        let before = line[..at].chars().next_back();
        if before.is_some_and(|ch| ch.is_alphanumeric() || ch == '_') {
            continue;
        }
        let name: String = line[at + 3..]
            .trim_start()
            .chars()
            .take_while(|ch| ch.is_alphanumeric() || *ch == '_')
            .collect();
        if !name.is_empty() {
            return Some((at, name));
        }
    }
    None
}

fn crate_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join(name)
}

fn rel(path: &Path) -> String {
    path.strip_prefix(crate_dir("")).unwrap_or(path).display().to_string()
}

#[test]
fn core_files_and_functions_stay_under_their_line_limits() {
    let mut too_long = Vec::new();
    let mut substep = None;
    for path in rust_files(&crate_dir("fiberflow-core/src")) {
        let src = fs::read_to_string(&path).unwrap();
        let n = src.lines().count();
        if n > MAX_FILE_LINES {
            too_long.push(format!("{}: {n} lines (file)", rel(&path)));
        }
        for (name, line, len) in functions(&code_only(&src)) {
            if len > MAX_FN_LINES {
                too_long.push(format!("{}:{line}: fn {name}: {len} lines", rel(&path)));
            }
            if name == "substep" && path.ends_with("sim.rs") {
                substep = Some(len);
            }
        }
    }
    assert!(too_long.is_empty(), "over the limits:\n{}", too_long.join("\n"));
    let substep = substep.expect("Simulation::substep in sim.rs");
    assert!(substep <= MAX_SUBSTEP_LINES, "Simulation::substep: {substep} lines");
}

#[test]
fn unsafe_code_is_confined_to_the_interpolation_kernels() {
    let src_dir = crate_dir("fiberflow-core/src");
    let allowed = src_dir.join("grid/interp");
    let offenders: Vec<String> = rust_files(&src_dir)
        .into_iter()
        .filter(|p| !p.starts_with(&allowed))
        .filter(|p| {
            let code = code_only(&fs::read_to_string(p).unwrap());
            code.split(|ch: char| !(ch.is_alphanumeric() || ch == '_'))
                .any(|w| w == "unsafe")
        })
        .map(|p| rel(&p))
        .collect();
    assert!(offenders.is_empty(), "unsafe outside grid/interp/: {offenders:?}");
}

#[test]
fn the_python_bindings_stay_under_their_line_budget() {
    let total: usize = rust_files(&crate_dir("fiberflow-py/src"))
        .iter()
        .map(|p| fs::read_to_string(p).unwrap().lines().count())
        .sum();
    assert!(total <= MAX_BINDING_LINES, "crates/fiberflow-py/src: {total} lines");
}

#[test]
fn the_scanner_measures_functions_and_ignores_braces_in_literals() {
    let src = "fn a() {\n    let s = \"}}\";\n    let c = '{';\n    // }\n}\ntrait T {\n    fn b(&self);\n}\n\
               fn c<'x>(v: &'x u8) -> u8 {\n    /* { */ *v\n}\n";
    let fns = functions(&code_only(src));
    assert_eq!(fns, vec![("a".to_string(), 1, 5), ("c".to_string(), 9, 3)]);
}
