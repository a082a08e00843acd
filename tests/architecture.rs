//! The structure of the source, read from the source:
//!
//! - the dependency rule between the pipeline's folders: every `crate::<folder>` path in a
//!   folder's files (use lines and inline paths, test modules included) must point to a
//!   folder the rule allows;
//! - `report` computes no statistic: it names no `statrs`, and from `stats` only types and
//!   constants (test code aside), so every figure, interval and test it shows comes from
//!   `stats`;
//! - no file of src over 800 lines, no function over 100.
//!
//! Rule: `numeric <- io <- model <- stats <- detect <- calib <- track <- check <- report
//! <- app` (a folder may use the folders before it), and `sim` may use `numeric`, `io` and
//! `model` only: the simulator judges the measurement code and must not share it.
//! `numeric` (median, mean and variance, slope, quantile) is at the bottom: every folder
//! may use it and it uses nothing. `stats` sits low because it is arithmetic on
//! trajectories (model) and needs no image processing: it may use `numeric`, `io` and
//! `model` only.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The layers in order; each may use those before it.
const LAYERS: [&str; 10] = [
    "numeric", "io", "model", "stats", "detect", "calib", "track", "check", "report", "app",
];

/// The folders `folder` may use.
fn allowed(folder: &str) -> BTreeSet<&'static str> {
    if folder == "sim" {
        return ["numeric", "io", "model"].into_iter().collect();
    }
    let i = LAYERS
        .iter()
        .position(|l| *l == folder)
        .unwrap_or_else(|| panic!("src/{folder}: a folder the rule does not know"));
    let mut s: BTreeSet<&str> = LAYERS[..i].iter().copied().collect();
    if folder == "app" {
        s.insert("sim");
    }
    s
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every folder named after `crate::` in `text`, and the folders of `use crate::{a, b}`.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        let before = text[..i].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // e.g. `omnitrack::` or `some_crate::`
        }
        let rest = &text[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    refs.insert(name);
                }
            }
            continue;
        }
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        refs.insert(name);
    }
    refs
}

/// Arrows against the rule, as "file uses crate::folder".
fn violations(src: &Path) -> Vec<String> {
    let folders: BTreeSet<String> = std::fs::read_dir(src)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            p.is_dir()
                .then(|| p.file_name().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    let mut bad = Vec::new();
    for folder in &folders {
        let ok = allowed(folder);
        let mut files = Vec::new();
        rust_files(&src.join(folder), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for r in crate_refs(&text) {
                let is_folder = folders.contains(&r);
                if is_folder && r != *folder && !ok.contains(r.as_str()) {
                    bad.push(format!("{} uses crate::{r}", f.display()));
                }
            }
        }
    }
    bad
}

#[test]
fn folders_use_only_what_the_rule_allows() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = violations(&src);
    assert!(
        bad.is_empty(),
        "arrows against the rule:\n{}",
        bad.join("\n")
    );
}

#[test]
fn every_folder_is_in_the_rule_and_has_a_module_doc() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        if !p.is_dir() {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let _ = allowed(&name);
        let doc = std::fs::read_to_string(p.join("mod.rs")).unwrap();
        assert!(
            doc.starts_with("//! "),
            "src/{name}/mod.rs has no module doc"
        );
    }
}

#[test]
fn the_checker_sees_a_wrong_arrow() {
    // A simulator file that used the measurement's point undistortion, and a model file
    // that used the tracker, must both be caught.
    let dir = tempfile::tempdir().unwrap();
    for (f, text) in [
        (
            "sim/mod.rs",
            "//! s\nuse crate::detect::rays::PointUndistorter;\n",
        ),
        ("model/mod.rs", "//! m\nfn f() { crate::track::track(); }\n"),
        ("track/mod.rs", "//! t\nuse crate::{model, detect};\n"),
        ("detect/mod.rs", "//! d\n"),
    ] {
        let p = dir.path().join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    let bad = violations(dir.path());
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(bad
        .iter()
        .any(|b| b.contains("sim") && b.ends_with("crate::detect")));
    assert!(bad
        .iter()
        .any(|b| b.contains("model") && b.ends_with("crate::track")));
}

#[test]
fn nothing_points_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in ["src", "tests", "docs", "calib", "bench", ".ci"] {
        if root.join(d).is_dir() {
            rust_files_any(&root.join(d), &mut files);
        }
    }
    for f in ["README.md", "Makefile", "Cargo.toml"] {
        files.push(root.join(f));
    }
    let needle = ["..", "/shared/"].concat();
    let needle2 = ["domain", ".md"].concat();
    for f in files {
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        for (n, line) in text.lines().enumerate() {
            assert!(
                !line.contains(&needle) && !line.contains(&needle2),
                "{}:{}: refers outside the repository: {line}",
                f.display(),
                n + 1
            );
        }
    }
}

fn rust_files_any(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files_any(&p, out);
        } else {
            out.push(p);
        }
    }
}

#[test]
fn omnitrack_does_not_load_the_libraries_it_has_no_use_for() {
    // OpenCV's imgcodecs and videoio and FFmpeg's libavdevice pull in some 170 shared
    // libraries (GDAL, GStreamer, SDL...): 0.2 s of dynamic linking before any command
    // did anything. omnitrack reads images with the image crate and libjpeg-turbo, and
    // loads libavdevice only for --device; the OpenCV baseline of `bench track` is a
    // binary of its own.
    let out = std::process::Command::new("ldd")
        .arg(env!("CARGO_BIN_EXE_omnitrack"))
        .output()
        .expect("ldd (Debian's libc-bin) lists the shared libraries");
    let libs = String::from_utf8_lossy(&out.stdout);
    assert!(libs.contains("libopencv_core"), "{libs}");
    for unwanted in ["libopencv_imgcodecs", "libopencv_videoio", "libavdevice"] {
        assert!(!libs.contains(unwanted), "omnitrack links {unwanted}");
    }
    let baseline = std::process::Command::new("ldd")
        .arg(env!("CARGO_BIN_EXE_omnitrack-opencv-decode"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&baseline.stdout).contains("libopencv_videoio"));
}

#[test]
fn stats_uses_only_model_io_and_the_numeric_helpers() {
    let want: BTreeSet<&str> = ["numeric", "io", "model"].into_iter().collect();
    assert_eq!(allowed("stats"), want);
    assert!(allowed("numeric").is_empty(), "numeric is the bottom layer");
    for folder in LAYERS.iter().chain(&["sim"]) {
        if *folder != "numeric" {
            assert!(allowed(folder).contains("numeric"), "{folder}");
        }
    }
}

#[test]
fn lib_lists_the_folders_in_layer_order() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let mods: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod "))
        .map(|l| l.split(';').next().unwrap().trim())
        .collect();
    let mut want: Vec<&str> = LAYERS.to_vec();
    want.push("sim");
    assert_eq!(
        mods, want,
        "src/lib.rs: the `pub mod` lines, in layer order, sim last"
    );
}

// ---------------------------------------------------------------- reading Rust source

/// `text` with the contents of comments, string literals and character literals
/// (delimiters included) replaced by spaces, byte for byte (newlines kept), so code can be
/// scanned for braces, keywords and paths without being misled by text.
fn mask(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = b.to_vec();
    let blank = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in &mut out[from..to.min(b.len())] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while i < b.len() {
        let prev_ident = i > 0 && ident(b[i - 1]);
        if b[i..].starts_with(b"//") {
            let end = b[i..]
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |k| i + k);
            blank(&mut out, i, end);
            i = end;
        } else if b[i..].starts_with(b"/*") {
            let (mut depth, mut j) = (1, i + 2);
            while j < b.len() && depth > 0 {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if !prev_ident && (b[i] == b'r' || b[i..].starts_with(b"br")) && {
            let k = if b[i] == b'b' { i + 2 } else { i + 1 };
            let hashes = b[k..].iter().take_while(|&&c| c == b'#').count();
            b.get(k + hashes) == Some(&b'"')
        } {
            // A raw string: r"...", r#"..."#, br"...".
            let k = if b[i] == b'b' { i + 2 } else { i + 1 };
            let hashes = b[k..].iter().take_while(|&&c| c == b'#').count();
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let body = k + hashes + 1;
            let end = b[body..]
                .windows(close.len())
                .position(|w| w == close.as_slice())
                .map_or(b.len(), |p| body + p + close.len());
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            blank(&mut out, i, j + 1);
            i = j + 1;
        } else if b[i] == b'\'' {
            // A character literal ('a', '\n', '\u{b0}', '°'), or a lifetime ('a).
            let rest = &text[i + 1..];
            let len = if rest.starts_with('\\') {
                // '\n', '\'', '\u{b0}': the closing quote after the escaped character.
                rest.get(2..).and_then(|r| r.find('\'')).map(|k| k + 4)
            } else {
                let c = rest.chars().next().map_or(0, char::len_utf8);
                (rest[c..].starts_with('\'')).then_some(c + 2)
            };
            match len {
                Some(n) => {
                    blank(&mut out, i, i + n);
                    i += n;
                }
                None => i += 1,
            }
        } else {
            i += 1;
        }
    }
    String::from_utf8(out).expect("only ASCII bytes were written over")
}

/// The byte offset just past the item starting at `from` in masked code: its first `{`
/// outside parentheses and brackets and the matching `}`, or a `;` first (an item
/// without a body). None when the text ends first.
fn item_end(code: &str, from: usize) -> Option<usize> {
    let b = code.as_bytes();
    let mut nest = 0i32;
    let mut i = from;
    while i < b.len() {
        match b[i] {
            b'(' | b'[' => nest += 1,
            b')' | b']' => nest -= 1,
            b';' if nest == 0 => return Some(i + 1),
            b'{' if nest == 0 => {
                let mut depth = 0;
                for (j, &c) in b.iter().enumerate().skip(i) {
                    match c {
                        b'{' => depth += 1,
                        b'}' => {
                            depth -= 1;
                            if depth == 0 {
                                return Some(j + 1);
                            }
                        }
                        _ => {}
                    }
                }
                return None;
            }
            _ => {}
        }
        i += 1;
    }
    None
}

/// Masked code without its `#[cfg(test)]` items, and the names of the test modules it
/// declares in files of their own (`#[cfg(test)] mod name;`).
fn without_test_code(code: &str) -> (String, Vec<String>) {
    let mut out = code.to_string();
    let mut test_mods = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find("#[cfg(test)]") {
        let start = from + k;
        let after = start + "#[cfg(test)]".len();
        let end = item_end(code, after).unwrap_or(code.len());
        let item: Vec<&str> = code[after..end].split_whitespace().collect();
        let item = item.join(" ");
        if let Some(name) = item
            .trim_start_matches("pub(crate) ")
            .trim_start_matches("pub(super) ")
            .trim_start_matches("pub ")
            .strip_prefix("mod ")
            .and_then(|m| m.strip_suffix(';'))
        {
            test_mods.push(name.trim().to_string());
        }
        let blanked: String = code[start..end]
            .chars()
            .map(|c| if c == '\n' { '\n' } else { ' ' })
            .collect();
        out.replace_range(start..end, &blanked);
        from = end;
    }
    (out, test_mods)
}

/// The files of `dir` (recursively) with their test code removed: (file, code). Files
/// of test modules (`#[cfg(test)] mod tests;` in `a/mod.rs` is `a/tests.rs` or
/// `a/tests/`, in `a/b.rs` it is `a/b/tests.rs`) are left out whole.
fn non_test_code(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    rust_files(dir, &mut files);
    files.sort();
    let mut test_paths: Vec<PathBuf> = Vec::new();
    let mut out = Vec::new();
    for f in &files {
        let (code, mods) = without_test_code(&mask(&std::fs::read_to_string(f).unwrap()));
        let stem = f.file_stem().unwrap().to_string_lossy().into_owned();
        let base = if stem == "mod" {
            f.parent().unwrap().to_path_buf()
        } else {
            f.with_extension("")
        };
        for m in mods {
            test_paths.push(base.join(format!("{m}.rs")));
            test_paths.push(base.join(m));
        }
        out.push((f.clone(), code));
    }
    out.retain(|(f, _)| !test_paths.iter().any(|t| f.starts_with(t)));
    out
}

/// Every path through `crate::` in masked code, use trees expanded: `crate::a::{b, c::D}`
/// gives [a, b] and [a, c, D]; a glob ends in "*", `self` is kept as a segment.
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    fn skip_ws(b: &[u8], i: &mut usize) {
        while *i < b.len() && b[*i].is_ascii_whitespace() {
            *i += 1;
        }
    }
    fn tree(b: &[u8], i: &mut usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
        skip_ws(b, i);
        if b.get(*i) == Some(&b'{') {
            *i += 1;
            loop {
                skip_ws(b, i);
                match b.get(*i) {
                    None => return,
                    Some(b'}') => {
                        *i += 1;
                        return;
                    }
                    Some(b',') => *i += 1,
                    _ => {
                        let before = *i;
                        tree(b, i, prefix.clone(), out);
                        if *i == before {
                            *i += 1; // not a path: step over it
                        }
                    }
                }
            }
        }
        if b.get(*i) == Some(&b'*') {
            *i += 1;
            let mut p = prefix;
            p.push("*".into());
            out.push(p);
            return;
        }
        let start = *i;
        while *i < b.len() && (b[*i].is_ascii_alphanumeric() || b[*i] == b'_') {
            *i += 1;
        }
        let mut p = prefix;
        if *i > start {
            p.push(String::from_utf8_lossy(&b[start..*i]).into_owned());
        }
        let mut j = *i;
        skip_ws(b, &mut j);
        if b[j..].starts_with(b"::") && *i > start {
            *i = j + 2;
            tree(b, i, p, out);
        } else if !p.is_empty() {
            out.push(p);
        }
    }
    let b = code.as_bytes();
    let mut out = Vec::new();
    for (k, _) in code.match_indices("crate::") {
        if k > 0 && (b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_') {
            continue; // e.g. `omnitrack::` or `some_crate::`
        }
        let mut i = k + "crate::".len();
        tree(b, &mut i, Vec::new(), &mut out);
    }
    out
}

/// What `report`'s code (under `src`, test code aside) computes itself, as "file: what":
/// any use of statrs, and anything it names from `stats` that is not a type or a constant
/// (a function, a module brought in to call into, `self`, a glob).
fn report_statistics(src: &Path) -> Vec<String> {
    let mut bad = Vec::new();
    for (f, code) in non_test_code(&src.join("report")) {
        let words = code.split(|c: char| !(c.is_alphanumeric() || c == '_'));
        if words.into_iter().any(|w| w == "statrs") {
            bad.push(format!("{}: uses statrs", f.display()));
        }
        for p in crate_paths(&code) {
            if p.first().map(String::as_str) != Some("stats") {
                continue;
            }
            let leaf = p.last().unwrap();
            let is_type_or_const = leaf.chars().next().is_some_and(|c| c.is_ascii_uppercase());
            if p.len() == 1 || !is_type_or_const {
                bad.push(format!("{}: names crate::{}", f.display(), p.join("::")));
            }
        }
    }
    bad
}

#[test]
fn report_only_formats_what_stats_computed() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = report_statistics(&src);
    assert!(
        bad.is_empty(),
        "report computes statistics of its own (compute them in stats; report may name \
         only stats' types and constants):\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_checker_sees_a_statistic_in_report() {
    let dir = tempfile::tempdir().unwrap();
    let files = [
        (
            "report/a.rs",
            "//! a\n\
             /// Formats [`crate::stats::group_stats`] (a doc link is no use).\n\
             use crate::stats::table4::{Table4, ANGLE_MERGE_DEG};\n\
             use crate::stats::group_report::GroupReport;\n\
             use crate::stats::{group_stats, table4::{self, Table4Row}};\n\
             use statrs::distribution::StudentsT;\n\
             fn f(t: &crate::stats::table4::Table4) -> String {\n\
                 let s = \"crate::stats::run_stats\";\n\
                 crate::stats::intervals::welch(a, b, 0.95);\n\
                 crate::stats::table4::Table4Cell::from_stats(g);\n\
                 format!(\"{s}\")\n\
             }\n\
             #[cfg(test)]\n\
             mod tests {\n    use crate::stats::run_stats;\n    fn t() { let _ = '{'; }\n}\n\
             #[cfg(test)]\n\
             mod fixtures;\n",
        ),
        (
            "report/a/fixtures.rs",
            "use crate::stats::table4::table4_from_groups;\n",
        ),
        (
            "report/b/mod.rs",
            "//! b\nuse crate::stats::*;\nfn g() { crate::stats::DEFINITIONS_HELP.len(); }\n",
        ),
        (
            "stats/mod.rs",
            "//! s\nuse statrs::distribution::ChiSquared;\n",
        ),
    ];
    for (f, text) in files {
        let p = dir.path().join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    let bad = report_statistics(dir.path());
    let want = [
        "a.rs: names crate::stats::group_stats",
        "a.rs: names crate::stats::table4::self",
        "a.rs: uses statrs",
        "a.rs: names crate::stats::intervals::welch",
        "a.rs: names crate::stats::table4::Table4Cell::from_stats",
        "mod.rs: names crate::stats::*",
    ];
    assert_eq!(bad.len(), want.len(), "{bad:#?}");
    for w in want {
        assert!(
            bad.iter().any(|b| b.ends_with(w)),
            "{w} not seen in {bad:#?}"
        );
    }
}

// ---------------------------------------------------------------- sizes

/// Largest file of src, lines.
const MAX_FILE_LINES: usize = 800;
/// Largest function of src, lines (from its `fn` line to its closing brace).
const MAX_FN_LINES: usize = 100;

/// Files allowed over the limits, relative to src (none: every file was split).
const SIZE_EXEMPT: [&str; 0] = [];

/// The functions of a file as (name, first line, last line), 1-based: every line that
/// starts (after indentation, `pub`/`pub(...)`, `const`, `async`, `unsafe`, `extern "C"`)
/// with `fn name`, to the brace closing its body (found in masked code, so braces in
/// strings and comments do not count); functions without a body are left out.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let code = mask(text);
    let line_of = |offset: usize| code[..offset].matches('\n').count() + 1;
    let mut out = Vec::new();
    let mut offset = 0;
    for line in code.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let mut rest = line.trim_start();
        if let Some(r) = rest.strip_prefix("pub") {
            if r.starts_with(' ') {
                rest = r.trim_start();
            } else if r.starts_with('(') {
                rest = r[r.find(')').map_or(0, |k| k + 1)..].trim_start();
            }
        }
        loop {
            let before = rest;
            for q in ["const ", "async ", "unsafe "] {
                rest = rest.strip_prefix(q).unwrap_or(rest).trim_start();
            }
            // `extern "C" `: the ABI string is masked to spaces.
            rest = rest.strip_prefix("extern ").unwrap_or(rest).trim_start();
            if rest == before {
                break;
            }
        }
        let Some(r) = rest.strip_prefix("fn ") else {
            continue;
        };
        let name: String = r
            .trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        let fn_at = start + line.find("fn ").expect("found above");
        match item_end(&code, fn_at) {
            Some(end) if code[..end].ends_with('}') => {
                out.push((name, line_of(fn_at), line_of(end - 1)));
            }
            Some(_) => {} // a declaration without a body
            None => out.push((name, line_of(fn_at), usize::MAX)),
        }
    }
    out
}

/// Files and functions of `src` over the limits, as "file: what", except `exempt`.
fn oversized(src: &Path, exempt: &[&str]) -> Vec<String> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.sort();
    let mut bad = Vec::new();
    for f in files {
        let rel = f
            .strip_prefix(src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if exempt.contains(&rel.as_str()) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let n = text.lines().count();
        if n > MAX_FILE_LINES {
            bad.push(format!("{rel}: {n} lines"));
        }
        for (name, first, last) in functions(&text) {
            if last == usize::MAX {
                bad.push(format!(
                    "{rel}: fn {name} (line {first}) has no closing brace"
                ));
            } else if last - first + 1 > MAX_FN_LINES {
                bad.push(format!(
                    "{rel}: fn {name} (line {first}) has {} lines",
                    last - first + 1
                ));
            }
        }
    }
    bad
}

#[test]
fn no_file_over_800_lines_and_no_function_over_100() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for f in SIZE_EXEMPT {
        assert!(src.join(f).is_file(), "exempt file src/{f} does not exist");
    }
    let bad = oversized(&src, &SIZE_EXEMPT);
    assert!(
        bad.is_empty(),
        "split these along their seams (at most {MAX_FILE_LINES} lines a file, \
         {MAX_FN_LINES} a function):\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_checker_sees_a_long_file_and_a_long_function() {
    let body = |n: usize| "    let _ = 1;\n".repeat(n);
    let dir = tempfile::tempdir().unwrap();
    let files = [
        ("long.rs", "// x\n".repeat(MAX_FILE_LINES + 1)),
        ("ok.rs", "// x\n".repeat(MAX_FILE_LINES)),
        // 2 + 99 = 101 lines, a bracketed `;` in its signature.
        ("a/mod.rs", format!("pub(crate) fn long(x: [u8; 4]) {{\n{}}}\n", body(99))),
        // 100 lines, with a brace and a `fn` in text and comments that must not count,
        // a nested function, and a declaration without a body.
        (
            "a/b.rs",
            format!(
                "impl A {{\n    pub const fn fine() -> u8 {{\n        let s = \"}}\\\" fn x() {{\";\n        // }}\n        let c = '}}';\n        fn inner() {{}}\n{}        0\n    }}\n    fn decl(&self);\n}}\n",
                "        let _ = 1;\n".repeat(93)
            ),
        ),
        ("exempt.rs", format!("fn huge() {{\n{}}}\n", body(200))),
        ("c.rs", "fn open() {\n    let _ = 1;\n".to_string()),
        (
            "d.rs",
            format!("async unsafe fn w<'a>(x: &'a str) -> [u8; 2] {{\n{}}}\n", body(99)),
        ),
    ];
    for (f, text) in &files {
        let p = dir.path().join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    let fns = functions(&files[3].1);
    assert_eq!(
        fns.iter()
            .map(|f| (f.0.as_str(), f.2 - f.1 + 1))
            .collect::<Vec<_>>(),
        [("fine", 100), ("inner", 1)]
    );
    let bad = oversized(dir.path(), &["exempt.rs"]);
    let want = [
        "a/mod.rs: fn long (line 1) has 101 lines".to_string(),
        "c.rs: fn open (line 1) has no closing brace".to_string(),
        "d.rs: fn w (line 1) has 101 lines".to_string(),
        format!("long.rs: {} lines", MAX_FILE_LINES + 1),
    ];
    assert_eq!(bad, want);
}

#[test]
fn masking_hides_text_and_keeps_code() {
    let src = "let a = '\\''; let b = '{'; let l: &'a str = r#\"}\"#; /* { /* } */ */ x(\"\\\"}\") // {\ny";
    let m = mask(src);
    assert_eq!(m.len(), src.len());
    assert!(!m.contains('{') && !m.contains('}'), "{m}");
    assert!(
        m.contains("&'a str") && m.contains("x(") && m.ends_with("\ny"),
        "{m}"
    );
}
