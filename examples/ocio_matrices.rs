//! Prints the matrices of `ocio/configs/cosmetic.ocio` from the built-in colour code,
//! so the OCIO config and `cosmetic::colour` share the same numbers.
//!
//! ```text
//! cargo run --example ocio_matrices
//! ```
//!
//! Each matrix is `cosmetic::colour::linear_matrix(from, to)` (f64: RGB→XYZ from the
//! published primaries, Bradford adaptation between D65 and the ACES white), printed as
//! the 16 row-major values of an OCIO `MatrixTransform` with Rust's shortest
//! round-trip `f64` formatting, so pasting them into YAML loses nothing.

use cosmetic::colour::{linear_matrix, ColourSpace};

fn ocio_matrix(from: ColourSpace, to: ColourSpace) -> String {
    let m = linear_matrix(from, to);
    let rows = [m.row(0), m.row(1), m.row(2)];
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        v.extend([r.x, r.y, r.z].iter().map(|x| format!("{x:?}")));
        v.push("0".into());
    }
    v.extend(["0", "0", "0", "1"].map(String::from));
    format!("[{}]", v.join(", "))
}

fn main() {
    use ColourSpace::*;
    for space in [AcesCg, Aces2065_1] {
        println!("# {} to_scene_reference ({} -> lin_rec709):", space.name(), space.name());
        println!("!<MatrixTransform> {{matrix: {}}}", ocio_matrix(space, LinRec709));
        println!("# {} from_scene_reference (lin_rec709 -> {}):", space.name(), space.name());
        println!("!<MatrixTransform> {{matrix: {}}}", ocio_matrix(LinRec709, space));
    }
}
