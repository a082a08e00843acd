//! Straight drives: the true poses of P moving at a constant velocity, its heading turning
//! at a constant rate.

use omnitrack::sim::vehicle::TruePose;

/// A straight drive at 30 fps.
pub struct Drive {
    /// Where P starts (m, floor frame).
    pub from: (f64, f64),
    /// Its velocity (m/s, floor frame).
    pub velocity_m_s: (f64, f64),
    /// The heading at the start (deg).
    pub phi0_deg: f64,
    /// How fast the heading turns (deg/s).
    pub yaw_rate_deg_s: f64,
    /// Frames.
    pub frames: usize,
}

impl Drive {
    /// The true pose of every frame.
    pub fn poses(&self) -> Vec<TruePose> {
        (0..self.frames)
            .map(|k| {
                let t = k as f64 / 30.0;
                TruePose {
                    time_s: t,
                    x_p: self.from.0 + self.velocity_m_s.0 * t,
                    y_p: self.from.1 + self.velocity_m_s.1 * t,
                    phi_deg: self.phi0_deg + self.yaw_rate_deg_s * t,
                }
            })
            .collect()
    }

    /// The same drive back: from where this one ends, along the same ground the other
    /// way, the heading turning back through the same values (at each place the heading
    /// this drive had there).
    #[allow(dead_code)]
    pub fn back(&self) -> Drive {
        let t = (self.frames.max(1) - 1) as f64 / 30.0;
        Drive {
            from: (
                self.from.0 + self.velocity_m_s.0 * t,
                self.from.1 + self.velocity_m_s.1 * t,
            ),
            velocity_m_s: (-self.velocity_m_s.0, -self.velocity_m_s.1),
            phi0_deg: self.phi0_deg + self.yaw_rate_deg_s * t,
            yaw_rate_deg_s: -self.yaw_rate_deg_s,
            frames: self.frames,
        }
    }
}
