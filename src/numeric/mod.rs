//! Generic numeric helpers on `f64` slices and points: the median, the mean with a
//! variance of chosen degrees of freedom, the least-squares slope of points, the quantile
//! of sorted values and the mean side of a polygon; BLAS kept on the calling thread, and
//! the allocator keeping large freed buffers. They know nothing about robots, images or
//! runs, so every folder may use them (the bottom of the layer rule in
//! tests/architecture.rs); this folder uses nothing of omnitrack.

/// Median of `values` (the average of the two middle values for an even count); NaN for
/// an empty slice. Sorts the slice (by `f64::total_cmp`).
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Mean and variance of `v` with `ddof` delta degrees of freedom: the sum of squared
/// deviations from the mean over (n - ddof); the caller guarantees `v.len() > ddof`
/// (otherwise the variance is infinite or negative, and the mean of nothing is NaN).
pub fn mean_var(v: &[f64], ddof: usize) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let ss: f64 = v.iter().map(|x| (x - mean).powi(2)).sum();
    (mean, ss / (n - ddof as f64))
}

/// Least-squares slope of y against x over `points` (x, y); None when all x are equal
/// (or there are no points).
pub fn ls_slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Quantile `p` (0 to 1) of non-empty `sorted` values (ascending), linear between order
/// statistics (numpy's default, "type 7"): position p (n - 1) from 0.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let pos = p * (sorted.len() - 1) as f64;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

/// The mean side length of a closed polygon given vertex by vertex (the points' units);
/// 0 for no points.
pub fn polygon_mean_side(q: &[(f64, f64)]) -> f64 {
    let n = q.len();
    (0..n)
        .map(|i| {
            let (a, b) = (q[i], q[(i + 1) % n]);
            (b.0 - a.0).hypot(b.1 - a.1)
        })
        .sum::<f64>()
        / n.max(1) as f64
}

/// Runs BLAS on the calling thread only (OpenBLAS: `openblas_set_num_threads(1)`, looked
/// up at run time, so nothing happens with another BLAS). OpenCV (calibration, tracking) hands
/// BLAS matrices of a few hundred rows at most, too small to gain from more threads; OpenBLAS's
/// threads instead spin between calls, taking a core from whatever else runs (the held-out
/// folds fitted in parallel, the decoding of a run's frames). Process-wide, set once.
pub fn single_threaded_blas() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: dlsym with RTLD_DEFAULT and a NUL-terminated name only looks a symbol
        // up; when found it is OpenBLAS's `void openblas_set_num_threads(int)`.
        unsafe {
            let f = libc::dlsym(libc::RTLD_DEFAULT, c"openblas_set_num_threads".as_ptr());
            if !f.is_null() {
                let set: extern "C" fn(libc::c_int) = std::mem::transmute(f);
                set(1);
            }
        }
    });
}

/// Keeps freed buffers of up to 32 MiB in the heap for the next allocation instead of
/// handing them back to the kernel (glibc: `mallopt` of `M_MMAP_THRESHOLD` and
/// `M_TRIM_THRESHOLD`; nothing elsewhere). A command that decodes one large image after
/// another (a 4K view is 8 MiB grey, its half-resolution copy and OpenCV's threshold images
/// a few more) otherwise gets fresh pages from the kernel for each, zeroed and faulted in
/// one at a time: `calibrate` on the 40 4K JPEG views of `make bench-calib` took about
/// 29 000 page faults and 0.15 s of system time, about 17 000 and 0.10 s with this. The
/// heap then stays at its peak size until the process ends, so long-running commands do
/// not call it. Process-wide.
pub fn keep_large_freed_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const MMAP_THRESHOLD_BYTES: libc::c_int = 32 << 20;
        const TRIM_THRESHOLD_BYTES: libc::c_int = 256 << 20;
        // SAFETY: mallopt only changes glibc's allocation parameters; both values are in
        // the range glibc accepts (the mmap threshold at most HEAP_MAX_SIZE / 2).
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
            libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_mean_side_of_a_triangle_a_square_and_nothing() {
        // The 3-4-5 triangle: sides 3, 4 and 5, mean 4.
        assert!((polygon_mean_side(&[(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)]) - 4.0).abs() < 1e-12);
        let square = [(1.0, 1.0), (3.0, 1.0), (3.0, 3.0), (1.0, 3.0)];
        assert!((polygon_mean_side(&square) - 2.0).abs() < 1e-12);
        assert_eq!(polygon_mean_side(&[]), 0.0);
    }

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        let mut v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(median(&mut v), 2.5);
        assert_eq!(v, [1.0, 2.0, 3.0, 4.0], "sorted in place");
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn mean_and_variance_by_ddof() {
        let v = [1.0, 2.0, 3.0, 6.0];
        let (m, s1) = mean_var(&v, 1);
        assert_eq!(m, 3.0);
        assert!((s1 - 14.0 / 3.0).abs() < 1e-12);
        assert!((mean_var(&v, 0).1 - 3.5).abs() < 1e-12);
    }

    #[test]
    fn slope_and_quantiles() {
        assert_eq!(ls_slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]), Some(2.0));
        assert_eq!(ls_slope(&[(1.0, 1.0), (1.0, 3.0)]), None);
        // Type-7 quantiles of 1..5: 0.25 -> 2, 0.1 -> 1.4.
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((quantile_sorted(&v, 0.25) - 2.0).abs() < 1e-12);
        assert!((quantile_sorted(&v, 0.1) - 1.4).abs() < 1e-12);
        assert_eq!(quantile_sorted(&v, 1.0), 5.0);
    }
}
