//! The cell formatting shared by the Markdown and LaTeX tables: numbers with 2 decimals,
//! signed differences, p-values, `v ± half-width` and `v [low, high]` cells, and a Table 4
//! row's cells in table order.

use crate::model::manifest::fmt_angle_deg;
use crate::stats::intervals::NoInterval;
use crate::stats::table4::{Table4Cell, Table4Row};

/// 2 decimals, as the paper prints; never "-0.00".
pub(super) fn fmt2(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

/// `n` decimals with an explicit sign (for differences).
pub(super) fn fmt_signed(v: f64, n: usize) -> String {
    let s = format!("{v:+.n$}");
    if s.trim_start_matches(['+', '-'])
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.replacen('-', "+", 1)
    } else {
        s
    }
}

pub(super) const DASH: &str = "—";

/// A p-value with 3 decimals, "<0.001" below that.
pub(super) fn fmt_p(p: f64) -> String {
    if p < 0.001 {
        "<0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// How the Markdown and LaTeX tables write their cells.
pub(super) struct CellStyle {
    /// A number (2 decimals).
    pub(super) num: fn(f64) -> String,
    /// A p-value.
    pub(super) p: fn(f64) -> String,
    /// The ± sign between a value and its half-width.
    pub(super) pm: &'static str,
    /// A cell without a value.
    pub(super) missing: &'static str,
}

/// An interval that cannot be computed (fewer than 2 kept runs).
pub(super) const NOT_AVAILABLE: &str = "n/a";

/// `n/a (reason)`, or `n/a` alone when the reason is unknown.
pub(super) fn not_available(why: Option<NoInterval>) -> String {
    match why {
        Some(w) => format!("{NOT_AVAILABLE} ({})", w.reason()),
        None => NOT_AVAILABLE.into(),
    }
}

impl CellStyle {
    /// `v ± h` with h the half-width of `ci`; `v ± n/a (reason)` when `measured` but
    /// without an interval; `v` alone for printed figures.
    pub(super) fn plus_minus(
        &self,
        v: f64,
        ci: Option<[f64; 2]>,
        why: Option<NoInterval>,
        measured: bool,
    ) -> String {
        match ci {
            Some([lo, hi]) => format!(
                "{}{}{}",
                (self.num)(v),
                self.pm,
                (self.num)(0.5 * (hi - lo))
            ),
            None if measured => format!("{}{}{}", (self.num)(v), self.pm, not_available(why)),
            None => (self.num)(v),
        }
    }

    /// `v [lo, hi]`; `v [n/a (reason)]` when `measured` but without an interval; `v`
    /// alone for printed figures.
    pub(super) fn bracketed(
        &self,
        v: f64,
        ci: Option<[f64; 2]>,
        why: Option<NoInterval>,
        measured: bool,
    ) -> String {
        match ci {
            Some([lo, hi]) => format!("{} [{}, {}]", (self.num)(v), (self.num)(lo), (self.num)(hi)),
            None if measured => format!("{} [{}]", (self.num)(v), not_available(why)),
            None => (self.num)(v),
        }
    }
}

/// The row's numbers in table order, each formatted by `style` or `style.missing`
/// where there is no value: trajectory angle, drift (no corr., with corr.) with the
/// half-width of its t interval, variance (both) with its interval,
/// standard deviation (both), improvement factor.
pub(super) fn value_cells(row: &Table4Row, style: &CellStyle) -> [String; 8] {
    let (nc, wc) = (row.no_correction, row.with_correction);
    let f = |c: Option<Table4Cell>, g: fn(&Table4Cell) -> f64| {
        c.map(|c| (style.num)(g(&c)))
            .unwrap_or_else(|| style.missing.into())
    };
    let drift = |c: Option<Table4Cell>| match c {
        None => style.missing.to_string(),
        Some(c) => style.plus_minus(
            c.drift_mean_deg_per_m,
            c.drift_mean_ci95_deg_per_m,
            c.no_intervals.drift_mean,
            c.drift_std_deg_per_m.is_some(),
        ),
    };
    let var = |c: Option<Table4Cell>| match c {
        None => style.missing.to_string(),
        Some(c) => style.bracketed(
            c.final_err_var_deg2,
            c.final_err_var_ci95_deg2,
            c.no_intervals.final_err_var,
            c.drift_std_deg_per_m.is_some(),
        ),
    };
    [
        fmt_angle_deg(row.trajectory_angle_deg),
        drift(nc),
        drift(wc),
        var(nc),
        var(wc),
        f(nc, |c| c.final_err_std_deg),
        f(wc, |c| c.final_err_std_deg),
        row.improvement_factor()
            .map(style.num)
            .unwrap_or_else(|| style.missing.into()),
    ]
}

/// The correction-effect cells: the difference of mean drift rate (without minus
/// with) ± the half-width of its Welch interval, and the p-value.
pub(super) fn effect_cells(row: &Table4Row, style: &CellStyle) -> [String; 2] {
    match row.correction_effect {
        None => [style.missing.into(), style.missing.into()],
        Some(e) => [
            style.plus_minus(
                e.drift_diff_deg_per_m,
                e.drift_diff_ci95_deg_per_m,
                e.drift_diff_ci95_na_reason,
                true,
            ),
            e.p_value
                .map(style.p)
                .unwrap_or_else(|| not_available(e.drift_diff_ci95_na_reason)),
        ],
    }
}
