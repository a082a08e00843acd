//! The LaTeX Table 4 (booktabs), 2 decimals as the paper, as a `table` float with the
//! paper's caption.

use crate::report::tables::cells::{effect_cells, fmt2, value_cells, CellStyle};
use crate::stats::table4::Table4;
use std::fmt::Write as _;

/// A LaTeX number: 2 decimals, negatives in math mode for a proper minus sign.
fn tex2(v: f64) -> String {
    let s = fmt2(v);
    if s.starts_with('-') {
        format!("${s}$")
    } else {
        s
    }
}

/// A LaTeX p-value: 3 decimals, `$<0.001$` below that.
fn tex_p(p: f64) -> String {
    if p < 0.001 {
        "$<0.001$".into()
    } else {
        format!("{p:.3}")
    }
}

/// LaTeX Table 4 (booktabs: \toprule, \midrule, \bottomrule; \multicolumn headers for
/// the no / with correction pairs), 2 decimals, as a `table` float with the paper's
/// caption. A measured table shows the intervals as [`table4_markdown`](super::table4_markdown) does (δ ± t
/// half-width, σ² [interval], Δδ and p columns) with the footnote below the
/// tabular.
pub fn table4_latex(t: &Table4) -> String {
    let measured = t.is_measured();
    let style = CellStyle {
        num: tex2,
        p: tex_p,
        pm: " $\\pm$ ",
        missing: "--",
    };
    let (cols, extra_head, extra_unit) = if measured {
        (
            "rrrrrrrrrr",
            " & $\\Delta\\delta$ [$^\\circ$/m] & $p$",
            " & no $-$ with & (Welch)",
        )
    } else {
        ("rrrrrrrr", "", "")
    };
    let mut s = String::new();
    s.push_str("% Requires \\usepackage{booktabs}\n");
    s.push_str("\\begin{table}[htbp]\n\\centering\n");
    s.push_str("\\caption{Average angular orientation errors with respect to distance traveled, without and with the dynamic direction correction. The highest and lowest scores were discarded.}\n");
    s.push_str("\\label{tab:orientation-drift}\n");
    let _ = writeln!(s, "\\begin{{tabular}}{{{cols}}}\n\\toprule");
    let _ = writeln!(s, "Trajectory & \\multicolumn{{2}}{{c}}{{Average orientation}} & \\multicolumn{{2}}{{c}}{{Final orientation error}} & \\multicolumn{{2}}{{c}}{{Std.\\ deviation of final}} & Improvement{extra_head} \\\\");
    let _ = writeln!(s, "angle & \\multicolumn{{2}}{{c}}{{error $\\delta$ [$^\\circ$/m]}} & \\multicolumn{{2}}{{c}}{{variance $\\sigma^2$ [$^\\circ{{}}^2$]}} & \\multicolumn{{2}}{{c}}{{orientation error $\\sigma$ [$^\\circ$]}} & factor{extra_unit} \\\\");
    s.push_str("\\cmidrule(lr){2-3} \\cmidrule(lr){4-5} \\cmidrule(lr){6-7}\n");
    let extra = if measured { " & &" } else { "" };
    let _ = writeln!(s, "$\\alpha$ [$^\\circ$] & no corr. & with corr. & no corr. & with corr. & no corr. & with corr. &{extra} \\\\\n\\midrule");
    for r in &t.rows {
        let mut cells = value_cells(r, &style).to_vec();
        if measured {
            cells.extend(effect_cells(r, &style));
        }
        let _ = writeln!(s, "{} \\\\", cells.join(" & "));
    }
    s.push_str("\\bottomrule\n\\end{tabular}\n");
    if measured {
        s.push_str("\\par\\smallskip\\footnotesize $\\pm$: half-width of the 95\\,\\% confidence interval of the trimmed mean $\\delta$, $t_{0.975,h-1}\\,s_w\\sqrt{n}/h$ ($h$ of $n$ runs kept, $s_w$ the winsorized standard deviation; Tukey--McLaughlin). $[a, b]$ after $\\sigma^2$: 95\\,\\% confidence interval of the trimmed variance, the variance of the kept runs expected for groups of $n$ runs ($\\sigma^2 m/q_{0.975}$, $\\sigma^2 m/q_{0.025}$, $m$ and $q$ the mean and quantiles of $\\sigma^2$'s distribution for normal runs trimmed alike; $\\chi^2_{h-1}$ when nothing is trimmed). $\\Delta\\delta$: mean drift rate without minus with correction, $\\pm$ the half-width of its 95\\,\\% Welch--Satterthwaite interval; $p$: two-sided $p$-value of Welch's $t$-test (Yuen's form for trimmed means). n/a (reason): no interval, and why.\n");
    }
    s.push_str("\\end{table}\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tables::test_data::{measured, PRINTED};
    use crate::stats::table4::paper_table4;

    #[test]
    fn paper_latex_has_booktabs_and_printed_values() {
        let tex = table4_latex(&paper_table4());
        for rule in [
            "\\toprule",
            "\\midrule",
            "\\bottomrule",
            "\\multicolumn{2}{c}",
            "\\cmidrule(lr){2-3}",
        ] {
            assert!(tex.contains(rule), "{rule} missing:\n{tex}");
        }
        let body: Vec<&str> = tex
            .lines()
            .filter(|l| l.ends_with("\\\\") && l.contains(" & "))
            .skip(3)
            .collect();
        assert_eq!(body.len(), 4, "{tex}");
        for (line, printed) in body.iter().zip(PRINTED) {
            let cells: Vec<&str> = line
                .trim_end_matches("\\\\")
                .split('&')
                .map(str::trim)
                .collect();
            for (c, p) in cells.iter().zip(printed) {
                assert_eq!(c.trim_matches('$'), p, "{line}");
            }
        }
        assert!(tex.contains("$-0.50$"));
        // Table rows must precede \bottomrule and follow \midrule.
        let (mid, bottom) = (
            tex.find("\\midrule").unwrap(),
            tex.find("\\bottomrule").unwrap(),
        );
        let row = tex.find("18.44 & 2.60").unwrap();
        assert!(mid < row && row < bottom);
    }

    #[test]
    fn measured_latex_shows_intervals_and_the_test() {
        let tex = table4_latex(&measured());
        assert!(
            tex.contains("18.44 & 3.00 $\\pm$ 0.25 & 0.50 $\\pm$ 0.25 & 0.25 [0.12, 1.00]"),
            "{tex}"
        );
        assert!(tex.contains("& 2.50 $\\pm$ 0.71 & $<0.001$ \\\\"), "{tex}");
        assert!(tex.contains("{rrrrrrrrrr}") && tex.contains("Welch--Satterthwaite"));
    }
}
