//! The harness for bad input: a command that must be refused (exit code 2, a message
//! naming the problem, no panic) and must leave the user's folder exactly as it was (no
//! file changed, added or removed: no output written, no temporary file left).

use super::cli::omnitrack;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file under `dir` with its bytes (the folder's state).
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

/// Runs omnitrack in `dir` and checks that it refused: exit code 2, no panic, the first
/// line of its message containing every one of `needles`, and no file of the folder
/// changed or added. Arguments naming a file of `dir` (or a file name) are made paths in
/// it; flags, `calib/...` and absolute paths are passed as they are. Returns the message.
pub fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = snapshot(dir);
    let args: Vec<String> = args
        .iter()
        .map(|a| {
            if a.starts_with('-') || a.contains('=') || a.starts_with("calib/") {
                a.to_string()
            } else {
                let p = dir.join(a);
                if p.exists() || a.contains('.') || a.ends_with('/') {
                    p.to_string_lossy().into_owned()
                } else {
                    a.to_string()
                }
            }
        })
        .collect();
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = omnitrack(&argv);
    assert_eq!(code, 2, "{argv:?}: {err}");
    assert!(!err.contains("panicked"), "{argv:?}: {err}");
    let first = err.lines().next().unwrap_or("");
    for n in needles {
        assert!(first.contains(n), "{argv:?}: `{n}` not in: {err}");
    }
    assert_eq!(snapshot(dir), before, "{argv:?} changed the folder");
    err
}

/// Every `.omnitrack-*` temporary file under `dir`.
#[allow(dead_code)]
pub fn temporaries(dir: &Path) -> Vec<PathBuf> {
    files_under(dir)
        .into_iter()
        .filter(|p| is_temporary(p))
        .collect()
}

/// Whether `p` is one of omnitrack's temporary files.
#[allow(dead_code)]
pub fn is_temporary(p: &Path) -> bool {
    p.file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with(".omnitrack-"))
}

/// The files under `dir`, by name only: a file renamed or removed while the folder is
/// listed (a running command's temporary) is skipped, not an error.
#[allow(dead_code)]
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(e.path()),
                Ok(_) => out.push(e.path()),
                Err(_) => {}
            }
        }
    }
    out
}
