//! RGB↔XYZ matrices from primaries (SMPTE RP 177) and the Bradford adaptation.

use glam::{DMat3, DVec3};

/// Primaries and white point as CIE 1931 xy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chromaticities {
    pub red: [f64; 2],
    pub green: [f64; 2],
    pub blue: [f64; 2],
    pub white: [f64; 2],
}

impl Chromaticities {
    /// ITU-R BT.709 primaries, D65 white.
    pub const REC709: Chromaticities = Chromaticities {
        red: [0.64, 0.33],
        green: [0.30, 0.60],
        blue: [0.15, 0.06],
        white: [0.3127, 0.3290],
    };
    /// ACES AP1 primaries (S-2014-004), ACES white.
    pub const AP1: Chromaticities = Chromaticities {
        red: [0.713, 0.293],
        green: [0.165, 0.830],
        blue: [0.128, 0.044],
        white: [0.32168, 0.33767],
    };
    /// ACES AP0 primaries (SMPTE ST 2065-1), ACES white.
    pub const AP0: Chromaticities = Chromaticities {
        red: [0.7347, 0.2653],
        green: [0.0, 1.0],
        blue: [0.0001, -0.0770],
        white: [0.32168, 0.33767],
    };

    /// The white point as XYZ with Y = 1.
    pub fn white_xyz(&self) -> DVec3 {
        xy_to_xyz(self.white)
    }

    /// Whether two sets agree to `tol` in every coordinate (EXR attributes are f32).
    pub fn approx_eq(&self, other: &Chromaticities, tol: f64) -> bool {
        let a = [self.red, self.green, self.blue, self.white];
        let b = [other.red, other.green, other.blue, other.white];
        a.iter().zip(&b).all(|(p, q)| (p[0] - q[0]).abs() <= tol && (p[1] - q[1]).abs() <= tol)
    }
}

fn xy_to_xyz(xy: [f64; 2]) -> DVec3 {
    DVec3::new(xy[0] / xy[1], 1.0, (1.0 - xy[0] - xy[1]) / xy[1])
}

/// Linear RGB → XYZ for the given primaries (SMPTE RP 177-1993, §3.3).
pub fn rgb_to_xyz(c: &Chromaticities) -> DMat3 {
    let p = DMat3::from_cols(xy_to_xyz(c.red), xy_to_xyz(c.green), xy_to_xyz(c.blue));
    let s = p.inverse() * c.white_xyz();
    DMat3::from_cols(p.x_axis * s.x, p.y_axis * s.y, p.z_axis * s.z)
}

/// Bradford chromatic adaptation from white `src` to white `dst` (both XYZ, Y = 1).
pub fn bradford(src: DVec3, dst: DVec3) -> DMat3 {
    // Bradford cone response matrix (Lam 1985; as in ICC.1 Annex E).
    let m = DMat3::from_cols(
        DVec3::new(0.8951, -0.7502, 0.0389),
        DVec3::new(0.2664, 1.7135, -0.0685),
        DVec3::new(-0.1614, 0.0367, 1.0296),
    );
    let s = m * src;
    let d = m * dst;
    let scale = DMat3::from_diagonal(d / s);
    m.inverse() * scale * m
}
