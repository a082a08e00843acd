//! The measured figures the tests print for `make accuracy`.

/// Prints one measured figure for `make accuracy` (bench/accuracy.py turns these lines
/// into docs/accuracy.md): the table it belongs to, what was
/// measured, under which setting, and the measurement, tagged with the test's name.
pub fn figure(table: &str, what: &str, setting: &str, measured: &str) {
    let test = std::thread::current()
        .name()
        .unwrap_or("unnamed")
        .to_string();
    eprintln!("FIGURE\t{table}\t{what}\t{setting}\t{measured}\t{test}");
}
