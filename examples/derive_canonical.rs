//! How the committed canonical face (`src/landmarks/canonical.rs`) was made.
//!
//! Generalised Procrustes analysis (similarity alignment, Gower 1975) of the given
//! 68-point `.pts` files, each also mirrored left↔right with the iBUG index
//! permutation so the mean is exactly symmetric, then placed in the unit frame with the
//! eye centres at (0.375, 0.42) and (0.625, 0.42).
//!
//! ```sh
//! cargo run --example derive_canonical -- ../shared/data/faces/{obama_official_2012,obama_congress_2009,biden_blue_room_2010,eileen_collins_nasa,vfa_sample1_a,vfa_sample3_a,vfa_sample6_a,vfa_sample6_b}.pts
//! ```
use cosmetic::landmarks::{mirror_index, read_landmarks, Origin};
use glam::DVec2;

fn centred_unit(s: &[DVec2]) -> Vec<DVec2> {
    let c = s.iter().copied().sum::<DVec2>() / s.len() as f64;
    let v: Vec<DVec2> = s.iter().map(|p| *p - c).collect();
    let n = v.iter().map(|p| p.length_squared()).sum::<f64>().sqrt();
    v.iter().map(|p| *p / n).collect()
}

/// Optimal similarity (rotation + scale) taking centred `s` onto centred `t`.
fn align(s: &[DVec2], t: &[DVec2]) -> Vec<DVec2> {
    let (mut a, mut b, mut n) = (0.0, 0.0, 0.0);
    for (p, q) in s.iter().zip(t) {
        a += p.dot(*q);
        b += p.perp_dot(*q);
        n += p.length_squared();
    }
    let (ca, sb) = (a / n, b / n);
    s.iter().map(|p| DVec2::new(ca * p.x - sb * p.y, sb * p.x + ca * p.y)).collect()
}

fn main() {
    let mut shapes = Vec::new();
    for path in std::env::args().skip(1) {
        let lm = read_landmarks(path.as_ref(), Origin::ZeroBased, None).expect("landmarks");
        let s: Vec<DVec2> = lm.points().iter().map(|p| p.as_dvec2()).collect();
        let mirrored: Vec<DVec2> =
            (0..68).map(|i| DVec2::new(-s[mirror_index(i)].x, s[mirror_index(i)].y)).collect();
        shapes.push(centred_unit(&s));
        shapes.push(centred_unit(&mirrored));
    }
    assert!(!shapes.is_empty(), "pass .pts files");
    let mut mean = shapes[0].clone();
    for _ in 0..20 {
        let aligned: Vec<Vec<DVec2>> = shapes.iter().map(|s| align(s, &mean)).collect();
        let sum: Vec<DVec2> =
            (0..68).map(|i| aligned.iter().map(|s| s[i]).sum::<DVec2>() / aligned.len() as f64).collect();
        mean = centred_unit(&sum);
    }
    // Place: eye line horizontal, IOD 0.25, eye midpoint at (0.5, 0.42).
    let eye = |r: std::ops::Range<usize>| mean[r.clone()].iter().copied().sum::<DVec2>() / r.len() as f64;
    let (er, el) = (eye(36..42), eye(42..48));
    let d = el - er;
    let (c, s) = (d.x / d.length(), d.y / d.length());
    let k = 0.25 / d.length();
    let mid = (er + el) / 2.0;
    println!("pub const CANONICAL_68: [[f32; 2]; 68] = [");
    for p in &mean {
        let q = *p - mid;
        let r = DVec2::new(c * q.x + s * q.y, -s * q.x + c * q.y) * k + DVec2::new(0.5, 0.42);
        println!("    [{:.6}, {:.6}],", r.x, r.y);
    }
    println!("];");
}
