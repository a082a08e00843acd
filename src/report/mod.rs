//! Everything drawn or tabulated for a person: Table 4 / Table 2 tables, plots, the
//! check's field map, the stand's uncertainty map, printables (board, sheet) and the drawing canvas behind them. May use
//! every measurement layer (`io`, `model`, `detect`, `calib`, `track`, `check`, `stats`);
//! nothing below it draws.

pub mod canvas;
pub mod field_map;
pub mod overlay;
pub mod plot;
pub mod print;
pub mod tables;
pub mod uncertainty_map;
