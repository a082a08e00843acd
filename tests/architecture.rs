//! The dependency rule between the pipeline's folders, read from the source: every
//! `crate::<folder>` path in a folder's files (use lines and inline paths, test modules
//! included) must point to a folder the rule allows.
//!
//! Rule: `io <- model <- stats <- detect <- calib <- track <- check <- report <- app`
//! (a folder may use the folders before it), and `sim` may use `io` and `model` only: the
//! simulator judges the measurement code and must not share it. `stats` sits low because
//! it is arithmetic on trajectories (model) and needs no image processing; calibration
//! uses its median.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The layers in order; each may use those before it.
const LAYERS: [&str; 9] = [
    "io", "model", "stats", "detect", "calib", "track", "check", "report", "app",
];

/// The folders `folder` may use.
fn allowed(folder: &str) -> BTreeSet<&'static str> {
    if folder == "sim" {
        return ["io", "model"].into_iter().collect();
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
