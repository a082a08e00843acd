//! The table writers, one output format a file: the paper's Table 4 (orientation drift
//! with and without the dynamic correction) as Markdown, CSV, LaTeX (booktabs) and JSON,
//! a measured-versus-truth comparison of two Table 4s, the per-run table, and Table 2
//! (expected versus obtained trajectory angle). They format the models of
//! [`crate::stats::table4`] and [`crate::stats::group_report`] and compute nothing: every
//! figure, interval and test comes from `stats`. All writers return the text; write it
//! with [`crate::io::write_atomic`].
//!
//! Markdown and LaTeX print 2 decimals, as the paper; CSV and JSON print every value in
//! full (shortest representation that reads back exactly).
//!
//! - `markdown.rs`: [`table4_markdown`], [`table4_comparison_markdown`],
//!   [`per_run_markdown`];
//! - `csv.rs`: [`table4_csv`];
//! - `latex.rs`: [`table4_latex`];
//! - `json.rs`: [`groups_json`];
//! - `table2.rs`: [`table2_markdown`], [`kinematics_table2_text`];
//! - `cells.rs`: the number and cell formats Markdown and LaTeX share.

mod cells;
mod csv;
mod json;
mod latex;
mod markdown;
mod table2;
#[cfg(test)]
mod test_data;

pub use csv::table4_csv;
pub use json::groups_json;
pub use latex::table4_latex;
pub use markdown::{per_run_markdown, table4_comparison_markdown, table4_markdown};
pub use table2::{kinematics_table2_text, table2_markdown};
