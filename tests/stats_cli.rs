//! `omnitrack stats` on trajectory CSVs: the tables, and bad input named to the line.

mod common;
use common::omnitrack;

use std::path::Path;

fn write_run(path: &Path, drift_deg_per_m: f64, final_extra_deg: f64) {
    // Still 0.5 s, then 2 m along x at 0.2 m/s, then still 0.5 s; phi drifts with distance.
    let mut s = String::from("frame,time_s,x_p,y_p,phi_deg,residual_mm\n");
    let fps = 20.0;
    let mut push = |x: f64, phi: f64, f: &mut u64| {
        s.push_str(&format!(
            "{},{:.4},{x:.6},1.2,{phi:.6},0.1\n",
            *f,
            *f as f64 / fps
        ));
        *f += 1;
    };
    let mut frame = 0u64;
    for _ in 0..10 {
        push(0.5, 0.0, &mut frame);
    }
    for k in 1..=200 {
        let d = 2.0 * k as f64 / 200.0;
        push(
            0.5 + d,
            drift_deg_per_m * d + final_extra_deg * d / 2.0,
            &mut frame,
        );
    }
    for _ in 0..10 {
        push(2.5, 2.0 * drift_deg_per_m + final_extra_deg, &mut frame);
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn stats_from_csv_runs_and_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    // Group A (no correction): drift rates 1, 2, 3, 4, 5 deg/m -> trimmed mean 3.
    // Group B (correction): 0.1 .. 0.5 -> 0.3.
    let mut a = Vec::new();
    let mut b = Vec::new();
    for k in 1..=5 {
        let pa = dir.join(format!("a{k}.csv"));
        write_run(&pa, k as f64, 0.0);
        a.push(format!("\"a{k}.csv\""));
        let pb = dir.join(format!("b{k}.csv"));
        write_run(&pb, 0.1 * k as f64, 0.0);
        b.push(format!("\"b{k}.csv\""));
    }
    let manifest = format!(
        "[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [{}]\n\n[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = true\nruns = [{}]\n",
        a.join(", "),
        b.join(", ")
    );
    std::fs::write(dir.join("runs.toml"), &manifest).unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (code, stdout, stderr) = omnitrack(&[
        "stats",
        "--runs",
        &s(&dir.join("runs.toml")),
        "--out",
        &s(&dir.join("t4.md")),
        "--json",
        &s(&dir.join("t4.json")),
        "--csv",
        &s(&dir.join("t4.csv")),
        "--latex",
        &s(&dir.join("t4.tex")),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("3.00") && stdout.contains("0.30"),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("t4.json")).unwrap()).unwrap();
    let g = &j["groups"][0];
    assert_eq!(g["runs"], 5);
    assert_eq!(g["kept"], 3);
    assert!((g["drift_mean_deg_per_m"].as_f64().unwrap() - 3.0).abs() < 0.01);
    // delta_final of the kept runs: 4, 6, 8 deg -> sample variance 4, std 2.
    assert!(
        (g["final_err_var_deg2"].as_f64().unwrap() - 4.0).abs() < 0.05,
        "{g}"
    );
    assert!((g["final_err_std_deg"].as_f64().unwrap() - 2.0).abs() < 0.02);
    assert_eq!(g["per_run"].as_array().unwrap().len(), 5);
    assert!(std::fs::read_to_string(dir.join("t4.tex"))
        .unwrap()
        .contains("\\toprule"));

    // A manifest naming a missing file: one line naming the manifest, the group and file.
    std::fs::write(dir.join("bad.toml"), manifest.replace("a3.csv", "a9.csv")).unwrap();
    std::fs::write(dir.join("t4.md"), "old").unwrap();
    let (code, _, stderr) = omnitrack(&[
        "stats",
        "--runs",
        &s(&dir.join("bad.toml")),
        "--out",
        &s(&dir.join("t4.md")),
    ]);
    assert_eq!(code, 2);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("bad.toml") && stderr.contains("a9.csv"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(dir.join("t4.md")).unwrap(), "old");

    // A CSV with a non-numeric value: file, line and field.
    let text = std::fs::read_to_string(dir.join("a2.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut broken = lines.clone();
    let bad_line = broken[7].replacen(",1.2,", ",one,", 1);
    broken[7] = &bad_line;
    std::fs::write(dir.join("a2.csv"), broken.join("\n")).unwrap();
    let (code, _, stderr) = omnitrack(&[
        "stats",
        "--runs",
        &s(&dir.join("runs.toml")),
        "--out",
        &s(&dir.join("t4.md")),
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("a2.csv: line 8: field `y_p`"), "{stderr}");
    // A group too small to trim.
    std::fs::write(dir.join("small.toml"), "[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [\"a1.csv\", \"a3.csv\"]\n").unwrap();
    let (code, _, stderr) = omnitrack(&[
        "stats",
        "--runs",
        &s(&dir.join("small.toml")),
        "--out",
        &s(&dir.join("t4.md")),
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("has 2 run(s)") && stderr.contains("needs at least 3"),
        "{stderr}"
    );
}
