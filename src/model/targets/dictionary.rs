//! The ArUco dictionaries by name and the bit patterns of their markers (OpenCV 4.6
//! contrib aruco): what a marker looks like, shared by detection, printing and the simulator.

use anyhow::{anyhow, bail, Result};
use opencv::aruco::{self, Dictionary};
use opencv::core::{self, Ptr};
use opencv::prelude::*;

/// The OpenCV predefined dictionaries, by the names used in board/sheet/robot files.
pub const DICTIONARY_NAMES: [&str; 21] = [
    "DICT_4X4_50",
    "DICT_4X4_100",
    "DICT_4X4_250",
    "DICT_4X4_1000",
    "DICT_5X5_50",
    "DICT_5X5_100",
    "DICT_5X5_250",
    "DICT_5X5_1000",
    "DICT_6X6_50",
    "DICT_6X6_100",
    "DICT_6X6_250",
    "DICT_6X6_1000",
    "DICT_7X7_50",
    "DICT_7X7_100",
    "DICT_7X7_250",
    "DICT_7X7_1000",
    "DICT_ARUCO_ORIGINAL",
    "DICT_APRILTAG_16h5",
    "DICT_APRILTAG_25h9",
    "DICT_APRILTAG_36h10",
    "DICT_APRILTAG_36h11",
];

/// Looks up an OpenCV predefined dictionary by name (e.g. "DICT_4X4_50").
pub fn dictionary_by_name(name: &str) -> Result<Ptr<Dictionary>> {
    let idx = DICTIONARY_NAMES
        .iter()
        .position(|n| *n == name)
        .ok_or_else(|| anyhow!("unknown dictionary `{name}` (expected an OpenCV name such as DICT_4X4_50, DICT_5X5_100, DICT_ARUCO_ORIGINAL, DICT_APRILTAG_36h11)"))?;
    Ok(aruco::get_predefined_dictionary_i32(idx as i32)?)
}

/// The first `n` markers of `base`, as a dictionary of its own: detection then cannot
/// report ids that the board or sheet does not use, which removes most false detections.
pub fn sub_dictionary(base: &Ptr<Dictionary>, n: usize) -> Result<Ptr<Dictionary>> {
    let total = base.bytes_list().rows() as usize;
    if n == 0 || n > total {
        bail!("dictionary has {total} markers, {n} requested");
    }
    let bytes = base
        .bytes_list()
        .row_range(&core::Range::new(0, n as i32)?)?
        .try_clone()?;
    let d = Dictionary::new(&bytes, base.marker_size(), base.max_correction_bits())?;
    Ok(Ptr::new(d))
}

/// Number of markers in a dictionary.
pub fn dictionary_len(d: &Ptr<Dictionary>) -> usize {
    d.bytes_list().rows() as usize
}

/// The full printed grid of marker `id` including its one-cell black border:
/// `(n + 2) x (n + 2)` cells, row 0 = the marker image's top row, `true` = black.
pub fn marker_bits(dict: &Ptr<Dictionary>, id: i32) -> Result<Vec<Vec<bool>>> {
    let n = dict.marker_size();
    if id < 0 || id as usize >= dictionary_len(dict) {
        bail!(
            "marker id {id} is not in the dictionary (ids 0..{})",
            dictionary_len(dict) - 1
        );
    }
    let bits = Dictionary::get_bits_from_byte_list(&dict.bytes_list().row(id)?, n)?;
    let side = (n + 2) as usize;
    let mut grid = vec![vec![true; side]; side];
    for (r, row) in grid.iter_mut().enumerate().take(side - 1).skip(1) {
        for (c, cell) in row.iter_mut().enumerate().take(side - 1).skip(1) {
            *cell = *bits.at_2d::<u8>(r as i32 - 1, c as i32 - 1)? == 0;
        }
    }
    Ok(grid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dictionary_names_resolve() {
        for n in DICTIONARY_NAMES {
            let d = dictionary_by_name(n).unwrap();
            assert!(dictionary_len(&d) >= 30, "{n}");
        }
        let e = dictionary_by_name("DICT_9X9_1").unwrap_err().to_string();
        assert!(e.contains("unknown dictionary `DICT_9X9_1`"), "{e}");
    }

    #[test]
    fn marker_bits_match_opencv_drawing() {
        let d = dictionary_by_name("DICT_4X4_50").unwrap();
        let bits = marker_bits(&d, 7).unwrap();
        let mut img = Mat::default();
        aruco::draw_marker(&d, 7, 6, &mut img, 1).unwrap();
        for r in 0..6 {
            for c in 0..6 {
                let black = *img.at_2d::<u8>(r, c).unwrap() < 128;
                assert_eq!(bits[r as usize][c as usize], black, "cell {r},{c}");
            }
        }
        assert!(bits[0].iter().all(|b| *b) && bits[5].iter().all(|b| *b));
        let sub = sub_dictionary(&d, 10).unwrap();
        assert_eq!(dictionary_len(&sub), 10);
        assert_eq!(marker_bits(&sub, 7).unwrap(), bits);
        assert!(marker_bits(&sub, 10).is_err());
    }
}
