//! Report writing: Table 4 / Table 2 tables and plots.

pub mod plot;
pub mod tables;
