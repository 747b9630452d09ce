//! The paper's figures and strapnav's targets.

use std::fmt;

/// The paper's figures (sec. 8 of the method description).
pub struct Paper {
    pub height_rms_m: f64,
    pub vd_rms_m_s: f64,
    pub vn_rms_m_s: f64,
    pub ve_rms_m_s: f64,
    pub outage_n_rms_m: f64,
    pub outage_e_rms_m: f64,
}

pub const PAPER: Paper = Paper {
    height_rms_m: 0.635,
    vd_rms_m_s: 0.023,
    vn_rms_m_s: 0.046,
    ve_rms_m_s: 0.042,
    outage_n_rms_m: 1.31,
    outage_e_rms_m: 1.66,
};

/// strapnav's targets: half the paper's figures; attitude and consistency bounds.
pub struct Targets {
    pub paper: Paper,
    pub roll_pitch_rms_deg: f64,
    pub yaw_rms_deg: f64,
    /// Share of errors inside ±2σ (fraction): below, the σ is too small; above, too large.
    pub inside_2sigma: [f64; 2],
}

pub const TARGETS: Targets = Targets {
    paper: Paper {
        height_rms_m: 0.32,
        vd_rms_m_s: 0.012,
        vn_rms_m_s: 0.023,
        ve_rms_m_s: 0.021,
        outage_n_rms_m: 0.65,
        outage_e_rms_m: 0.83,
    },
    roll_pitch_rms_deg: 0.1,
    yaw_rms_deg: 0.3,
    inside_2sigma: [0.90, 0.995],
};

/// What a figure must be to pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// value ≤ max
    AtMost(f64),
    /// min ≤ value ≤ max
    Within(f64, f64),
}

impl Bound {
    pub fn admits(&self, value: f64) -> bool {
        match *self {
            Bound::AtMost(max) => value <= max,
            Bound::Within(min, max) => (min..=max).contains(&value),
        }
    }

    /// The same bound with its limits multiplied by `k` (fractions shown as percent).
    pub fn scaled(&self, k: f64) -> Bound {
        match *self {
            Bound::AtMost(max) => Bound::AtMost(max * k),
            Bound::Within(min, max) => Bound::Within(min * k, max * k),
        }
    }
}

impl fmt::Display for Bound {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Bound::AtMost(max) => write!(f, "≤ {max}"),
            Bound::Within(min, max) => write!(f, "{min}–{max}"),
        }
    }
}
