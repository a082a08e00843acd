//! The statistics' definitions as plain text (`omnitrack stats --help`).

/// The definitions above as plain text, for `omnitrack stats --help`.
pub const DEFINITIONS_HELP: &str = "\
Statistics (as in the paper's Table 4; the full definitions are in docs/conventions.md):
Per run, from the frames where the marker was measured:
  Start segment: the frames until P first moves 5 mm from its first measured position.
  End segment: the frames after P last moves 5 mm from its final measured position.
  phi_start, P_start, phi_end, P_end: medians over those segments.
  delta_final = phi_end - phi_start [deg]: the final orientation error.
  L: distance travelled by P between the segments, arc length over positions resampled
     every 10 mm of motion (each node averages the frames of its 10 mm, so measurement
     noise does not inflate L).
  Drift rate = delta_final / L [deg/m]; also the least-squares slope of phi against
     distance travelled (one point per 10 mm node).
  Obtained trajectory angle: direction of P_end - P_start in the body frame at phi_start,
     wrap(atan2(dy, dx) - phi_start): 0 = sideways (body x), 90 = along the main axis.
  Mean speed = L / time between the segments, beside the expected speed.
Per group (same trajectory angle and correction setting):
  Sort the runs by drift rate (stable: of equal rates the run listed first is the lower),
  drop the `trim` highest and `trim` lowest (--trim, 1 in the paper), keep the rest.
  Average orientation error [deg/m] = mean drift rate of the kept runs; its spread is
  the standard deviation of the drift rate over the kept runs (same ddof) [deg/m].
  Final orientation error variance and standard deviation = variance (sample, n - 1, or
  n - ddof with --ddof) and its square root of delta_final over the kept runs.
  Obtained trajectory angle: mean and standard deviation over the kept runs.
Uncertainty (95 % intervals; n runs, h kept):
  delta: trimmed mean +- t(0.975, h - 1) s_w sqrt(n) / h, s_w the winsorized standard
     deviation (the dropped runs set to the nearest kept drift rate; Tukey-McLaughlin);
     also a bootstrap percentile interval (10 000 resamples of the n runs, each trimmed
     alike, seed 14) in the JSON and CSV, for groups of 5 or more runs.
  sigma^2: interval of the trimmed variance theta_n (the kept runs' variance expected for
     groups of n runs): [m s^2 / q(0.975), m s^2 / q(0.025)], m and q the mean and
     quantiles of s^2 / sigma^2 for n normal runs trimmed alike (200 000 simulated
     groups, seed 15; chi2(h - 1) / (h - 1) when nothing is trimmed); s^2 with h - 1
     whatever --ddof.
  Per trajectory angle: delta(no correction) - delta(with correction) with its
     Welch-Satterthwaite interval and the two-sided p-value of Welch's t-test (Yuen's
     form for trimmed means: d = (n - 1) s_w^2 / (h (h - 1)) per group).
  Per run (--per-run, JSON drift_se_deg_per_m): the drift rate's standard error from
     the heading scatter over the start and end segments and the path length's error.
  No interval where it is not defined or meaningful: n/a (reason) in Markdown, null and
     <interval>_na_reason in JSON (e.g. fewer than 2 kept runs).
A run file that is the same as another run of the manifest (a link, a byte-identical
copy) is used once, with a warning.
";
