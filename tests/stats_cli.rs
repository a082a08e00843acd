//! `omnitrack stats` on trajectory CSVs: the tables, and bad input named to the line.

mod common {
    pub mod cli;
}
use common::cli::omnitrack;

use omnitrack::stats::intervals;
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

/// Runs a1.csv .. a<n>.csv in `dir` drifting 1 .. n deg/m ([`write_run`]), as the
/// manifest lists them (quoted).
fn drift_runs(dir: &Path, n: usize) -> Vec<String> {
    (1..=n)
        .map(|k| {
            write_run(&dir.join(format!("a{k}.csv")), k as f64, 0.0);
            format!("\"a{k}.csv\"")
        })
        .collect()
}

/// runs.toml in `dir`: one group at 0 deg without correction of `runs` (quoted).
fn one_group_manifest(dir: &Path, runs: &[String]) {
    let manifest = format!(
        "[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [{}]\n",
        runs.join(", ")
    );
    std::fs::write(dir.join("runs.toml"), manifest).unwrap();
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

/// A 2 m run along x at drift rate `drift_deg_per_m`, resting 10 frames at each end with
/// heading noise +-`noise_deg` alternating frame to frame (segment medians unchanged).
fn write_noisy_run(path: &Path, drift_deg_per_m: f64, noise_deg: f64) {
    let mut s = String::from("frame,time_s,x_p,y_p,phi_deg,residual_mm\n");
    let mut rows: Vec<(f64, f64)> = Vec::new();
    for i in 0..10 {
        rows.push((0.5, if i % 2 == 0 { noise_deg } else { -noise_deg }));
    }
    for k in 1..200 {
        let d = 0.01 * k as f64;
        rows.push((0.5 + d, drift_deg_per_m * d));
    }
    for i in 0..10 {
        let e = if i % 2 == 0 { noise_deg } else { -noise_deg };
        rows.push((2.5, 2.0 * drift_deg_per_m + e));
    }
    for (f, (x, phi)) in rows.iter().enumerate() {
        s.push_str(&format!(
            "{f},{:.4},{x:.6},1.2,{phi:.6},0.1\n",
            f as f64 / 20.0
        ));
    }
    std::fs::write(path, s).unwrap();
}

/// `omnitrack stats` on crafted runs: Table 4's intervals in the Markdown cells and as
/// numbers in the JSON and CSV, Welch's test of the correction, and each run's drift
/// standard error in `--per-run` and the JSON. Reference values from scipy 1.17.1
/// (numpy 2), 5 runs per group trimmed 1 at each end (scipy's proportion 0.2):
///
/// ```text
/// a = np.array([1, 2, 3, 4, 5.]); b = a / 10                       (drift rates)
/// mstats.trimmed_mean_ci(a, limits=(0.2, 0.2), alpha=0.05)  -> [-0.20700799576494244, 6.207007995764942]
/// r = stats.ttest_ind(a, b, equal_var=False, trim=0.2)
/// r.pvalue -> 0.0791274526978689, r.df -> 2.03999600039996,
/// r.confidence_interval(0.95) -> (-0.7651116324058349, 6.165111632405836)
/// ```
///
/// The kept final errors are 4, 6, 8 (variance 4); their interval is omnitrack's trimmed
/// variance interval of 3 kept of 5 (`intervals::trimmed_var_interval`, checked against
/// an independent simulation in the library's tests).
///
/// The per-run SE by hand: each 10-frame segment alternates +-0.03 deg (s^2 = 10 *
/// 0.03^2 / 9, n_eff = 10 as the lag-1 correlation is negative), so the median's SE is
/// sqrt(pi/2 * s^2 / 10) and the drift's sqrt(2) SE / 2 m = 0.03 sqrt(pi / 9) / 2.
#[test]
fn stats_reports_intervals_welch_and_per_run_se() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 1..=5 {
        write_noisy_run(&dir.join(format!("a{k}.csv")), k as f64, 0.03);
        a.push(format!("\"a{k}.csv\""));
        write_noisy_run(&dir.join(format!("b{k}.csv")), 0.1 * k as f64, 0.03);
        b.push(format!("\"b{k}.csv\""));
    }
    let manifest = format!(
        "[[group]]\ntrajectory_angle_deg = 45.0\ncorrection = false\nruns = [{}]\n\n[[group]]\ntrajectory_angle_deg = 45.0\ncorrection = true\nruns = [{}]\n",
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
        "--per-run",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let close = |got: f64, want: f64| (got - want).abs() <= 1e-6 * want.abs().max(1.0);
    // Markdown: δ ± t half-width, σ² [interval], Δδ ± Welch half-width, p.
    let md = std::fs::read_to_string(dir.join("t4.md")).unwrap();
    let row: Vec<&str> = md
        .lines()
        .find(|l| l.starts_with("| 45 |"))
        .unwrap()
        .trim_matches('|')
        .split('|')
        .map(str::trim)
        .collect();
    assert_eq!(row[1], "3.00 ± 3.21", "{md}");
    assert_eq!(row[2], "0.30 ± 0.32", "{md}");
    let want_v = intervals::trimmed_var_interval(5, 1, 4.0, intervals::CONFIDENCE).unwrap();
    assert_eq!(
        row[3],
        format!("4.00 [{:.2}, {:.2}]", want_v[0], want_v[1]),
        "{md}"
    );
    assert!(
        want_v[0] > 0.5 && want_v[0] < 4.0 && want_v[1] > 100.0,
        "{want_v:?}"
    );
    assert_eq!(row[10], "2.70 ± 3.47", "{md}");
    assert_eq!(row[11], "0.079", "{md}");
    assert!(
        md.contains("±: half-width of the 95 % confidence interval"),
        "{md}"
    );
    assert!(stdout.contains(&md), "stdout repeats the table");

    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("t4.json")).unwrap()).unwrap();
    let g = &j["groups"][0];
    let pair = |v: &serde_json::Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
    let ci = pair(&g["drift_mean_ci95_deg_per_m"]);
    assert!(
        close(ci[0], -0.20700799576494244) && close(ci[1], 6.207007995764942),
        "{ci:?}"
    );
    let v = pair(&g["final_err_var_ci95_deg2"]);
    assert!(close(v[0], want_v[0]) && close(v[1], want_v[1]), "{v:?}");
    assert!(g["final_err_var_ci95_na_reason"].is_null(), "{g}");
    let boot = pair(&g["drift_mean_boot_ci95_deg_per_m"]);
    assert!(
        boot[0] >= 1.0 && boot[0] < 3.0 && boot[1] > 3.0 && boot[1] <= 5.0,
        "{boot:?}"
    );
    assert_eq!(g["bootstrap_seed"], 14);
    let c = &j["corrections"][0];
    assert_eq!(c["trajectory_angle_deg"], 45.0);
    assert!(close(c["drift_diff_deg_per_m"].as_f64().unwrap(), 2.7));
    assert!(
        close(c["p_value"].as_f64().unwrap(), 0.0791274526978689),
        "{c}"
    );
    let dci = pair(&c["drift_diff_ci95_deg_per_m"]);
    assert!(
        close(dci[0], -0.7651116324058349) && close(dci[1], 6.165111632405836),
        "{dci:?}"
    );
    let se_want = 0.03 * (std::f64::consts::PI / 9.0).sqrt() / 2.0;
    for r in g["per_run"].as_array().unwrap() {
        let se = r["drift_se_deg_per_m"].as_f64().unwrap();
        assert!(close(se, se_want), "{se} vs {se_want}");
    }
    // CSV: the same bounds as numbers.
    let csv = std::fs::read_to_string(dir.join("t4.csv")).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let vals: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let field = |n: &str| -> f64 {
        vals[head.iter().position(|h| *h == n).unwrap()]
            .parse()
            .unwrap()
    };
    assert!(close(
        field("no_correction_drift_mean_ci95_low_deg_per_m"),
        -0.20700799576494244
    ));
    assert!(close(
        field("with_correction_drift_mean_ci95_high_deg_per_m"),
        0.6207007995764942
    ));
    assert!(close(field("p_value"), 0.0791274526978689));
    // --per-run: every run's drift with its SE, kept or not.
    let per_run: Vec<&str> = stdout.lines().filter(|l| l.contains(".csv |")).collect();
    assert_eq!(per_run.len(), 10, "{stdout}");
    assert!(
        per_run[0].contains("a1.csv | no | 1.000 ± 0.009 |"),
        "{}",
        per_run[0]
    );
    assert!(
        per_run[2].contains("a3.csv | yes | 3.000 ± 0.009 |"),
        "{}",
        per_run[2]
    );
}

#[test]
fn the_example_manifest_in_data_gives_table4_and_the_plots() {
    // data/example/runs.toml: four groups of five measured runs of the simulated stand,
    // whose correction controller cuts the drift several times (sim/vehicle).
    let d = tempfile::tempdir().unwrap();
    let md = d.path().join("table4.md");
    let json = d.path().join("t4.json");
    let (code, _, err) = omnitrack(&[
        "stats",
        "--runs",
        "data/example/runs.toml",
        "--out",
        md.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let t4: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let groups = t4["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 4);
    for g in groups {
        assert_eq!((g["runs"].as_u64(), g["kept"].as_u64()), (Some(5), Some(3)));
    }
    let drift = |angle: f64, corr: bool| {
        groups
            .iter()
            .find(|g| g["trajectory_angle_deg"] == angle && g["correction"] == corr)
            .unwrap()["drift_mean_deg_per_m"]
            .as_f64()
            .unwrap()
    };
    for angle in [18.44, 90.0] {
        let factor = drift(angle, false) / drift(angle, true);
        assert!(factor > 2.0, "{angle} deg: improvement {factor}");
    }
    let out = d.path().join("results");
    let (code, _, err) = omnitrack(&[
        "process",
        "--runs",
        "data/example/runs.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for f in [
        "table4.md",
        "drift.svg",
        "trajectories_a18_nc.svg",
        "heading_a90_wc.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

/// A run given twice under other names (a byte-identical copy, a hard link) is used once
/// with a warning; the group then keeps 2 of 4 runs: σ²'s interval is finite (1 degree of
/// freedom has an upper bound), the bootstrap of 4 runs is n/a with its reason in the JSON
/// (null and `drift_mean_boot_ci95_na_reason`), and nothing prints NaN.
#[test]
fn a_run_given_twice_is_used_once_and_two_kept_runs_have_finite_intervals() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let mut a = drift_runs(dir, 4);
    std::fs::copy(dir.join("a4.csv"), dir.join("a4_copy.csv")).unwrap();
    std::fs::hard_link(dir.join("a2.csv"), dir.join("a2_link.csv")).unwrap();
    a.extend(["\"a4_copy.csv\"".to_string(), "\"a2_link.csv\"".to_string()]);
    one_group_manifest(dir, &a);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (code, stdout, stderr) = omnitrack(&[
        "stats",
        "--runs",
        &s(&dir.join("runs.toml")),
        "--out",
        &s(&dir.join("t4.md")),
        "--json",
        &s(&dir.join("t4.json")),
        "--latex",
        &s(&dir.join("t4.tex")),
    ]);
    assert_eq!(code, 0, "{stderr}");
    for (repeat, first) in [("a4_copy.csv", "a4.csv"), ("a2_link.csv", "a2.csv")] {
        let w = format!(
            "omnitrack: warning: {} is the same as {}; used once",
            dir.join(repeat).display(),
            dir.join(first).display()
        );
        assert!(stderr.contains(&w), "{stderr}");
    }
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("t4.json")).unwrap()).unwrap();
    let g = &j["groups"][0];
    assert_eq!(
        (g["runs"].as_u64(), g["kept"].as_u64()),
        (Some(4), Some(2)),
        "{g}"
    );
    // Kept drift rates 2 and 3 (final errors 4 and 6, variance 2): not 2.62 ± 0.00.
    assert!(
        (g["drift_mean_deg_per_m"].as_f64().unwrap() - 2.5).abs() < 1e-3,
        "{g}"
    );
    let want = intervals::trimmed_var_interval(4, 1, 2.0, intervals::CONFIDENCE).unwrap();
    let v = &g["final_err_var_ci95_deg2"];
    let (lo, hi) = (v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    assert!(
        (lo / want[0] - 1.0).abs() < 1e-3 && (hi / want[1] - 1.0).abs() < 1e-3,
        "{v}"
    );
    assert!(lo < 2.0 && hi > 100.0, "{v}");
    assert!(g["drift_mean_ci95_deg_per_m"][1].as_f64().is_some(), "{g}");
    assert!(g["drift_mean_boot_ci95_deg_per_m"].is_null(), "{g}");
    assert_eq!(
        g["drift_mean_boot_ci95_na_reason"],
        "fewer than 5 runs to resample"
    );
    let md = std::fs::read_to_string(dir.join("t4.md")).unwrap();
    let tex = std::fs::read_to_string(dir.join("t4.tex")).unwrap();
    for text in [&md, &tex, &stdout] {
        assert!(!text.to_lowercase().contains("nan"), "{text}");
    }
    let row = md.lines().find(|l| l.starts_with("| 0 |")).unwrap();
    assert!(
        row.contains(&format!("2.00 [{:.2}, {:.2}]", want[0], want[1])),
        "{row}"
    );
}

#[test]
fn process_never_writes_its_tables_or_plots_over_a_run() {
    // A run saved as results/table4.csv: refused before any work, the run kept byte
    // for byte, nothing written.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let results = dir.join("results");
    std::fs::create_dir(&results).unwrap();
    let a = drift_runs(dir, 4);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let name = "table4.csv";
    let run = results.join(name);
    write_run(&run, 2.5, 0.0);
    let before = std::fs::read(&run).unwrap();
    let manifest = format!(
        "[[group]]\ntrajectory_angle_deg = 0.0\ncorrection = false\nruns = [{}, \"results/{name}\"]\n",
        a.join(", ")
    );
    std::fs::write(dir.join("runs.toml"), &manifest).unwrap();
    let (code, _, stderr) = omnitrack(&[
        "process",
        "--runs",
        &s(&dir.join("runs.toml")),
        "--out",
        &s(&results),
    ]);
    assert_eq!(code, 2, "{name}: {stderr}");
    assert!(
        stderr.contains(&format!("{name}: is also the input"))
            && stderr.contains("refusing to overwrite an input"),
        "{name}: {stderr}"
    );
    assert_eq!(std::fs::read(&run).unwrap(), before, "{name} changed");
    let left: Vec<_> = std::fs::read_dir(&results)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from(name)], "{name}");
}

#[test]
fn a_run_cut_off_while_moving_is_kept_with_a_warning_in_the_table() {
    // Five runs at rest at both ends; a copy of one cut 100 rows into its motion (as a
    // recording stopped too early): kept (the definitions allow a 1-frame segment), but
    // the warning names it, on stderr and in the table's file.
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let mut runs = drift_runs(dir, 5);
    let full = std::fs::read_to_string(dir.join("a3.csv")).unwrap();
    let cut: Vec<&str> = full.lines().take(1 + 110).collect();
    std::fs::write(dir.join("cut.csv"), cut.join("\n") + "\n").unwrap();
    runs.push("\"cut.csv\"".into());
    one_group_manifest(dir, &runs);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (code, _, stderr) = omnitrack(&[
        "stats",
        "--runs",
        &s(&dir.join("runs.toml")),
        "--out",
        &s(&dir.join("t4.md")),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let want = "cut.csv: kept in `0 deg, no correction`, but its end segment has 1 frame(s)";
    assert!(
        stderr.contains(want) && stderr.contains("still moving"),
        "{stderr}"
    );
    let md = std::fs::read_to_string(dir.join("t4.md")).unwrap();
    assert!(
        md.contains(&format!("- {}", dir.join(want).display())),
        "{md}"
    );
    assert_eq!(
        md.matches("\n- ").count(),
        1,
        "only the cut run is warned of: {md}"
    );
}
