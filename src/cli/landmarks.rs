//! `cosmetic landmarks IMAGE`: detect faces and write their 68 points; and the one
//! resolver every command uses when a landmark file is not given ([`resolve`],
//! [`resolve_checked`], [`detected_with_mesh`]).

use super::transfer::IoArgs;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::landmarks::Landmarks;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct LandmarksArgs {
    /// The image to find faces in.
    pub image: PathBuf,
    /// Write the chosen face's 68 points here (iBUG .pts, 0-based pixel centres; or .json).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write the image with every face's points drawn on it (sRGB PNG): the 68 points
    /// of the chosen face in red, the dense mesh in green.
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Write the chosen face's 468 dense mesh points here (JSON `{"points": ...}`).
    #[arg(long)]
    pub dense: Option<PathBuf>,
    #[command(flatten)]
    pub io: IoArgs,
}

/// The 68 points of `image` (read from `image_path`): from `file` when given, else
/// detected (the face chosen by `--face`, default the largest).
pub fn resolve(io: &IoArgs, file: Option<&Path>, image: &Image, image_path: &Path) -> Result<Landmarks> {
    match file {
        Some(f) => io.read_landmarks(f, image),
        None => detected(io, image, image_path),
    }
}

/// [`resolve`], then the face mesh of the points checked ([`crate::mesh::FaceMesh::new`]),
/// its errors naming the landmark file, or the image when detected.
pub fn resolve_checked(
    io: &IoArgs,
    file: Option<&Path>,
    image: &Image,
    image_path: &Path,
) -> Result<Landmarks> {
    let lm = resolve(io, file, image, image_path)?;
    crate::mesh::FaceMesh::new(&lm, file.unwrap_or(image_path))?;
    Ok(lm)
}

fn detected(io: &IoArgs, image: &Image, image_path: &Path) -> Result<Landmarks> {
    detected_with_mesh(io, image, image_path).map(|(lm, _)| lm)
}

/// The 68 points and the 468 dense mesh points of the face detected in `image` (chosen
/// by `--face`, default the largest).
#[cfg(feature = "detect")]
pub fn detected_with_mesh(
    io: &IoArgs,
    image: &Image,
    image_path: &Path,
) -> Result<(Landmarks, Vec<glam::Vec2>)> {
    let d = detector(io.models.as_deref())?;
    let f = d.face(image, io.face, image_path)?;
    Ok((f.landmarks(), f.mesh))
}

#[cfg(not(feature = "detect"))]
pub fn detected_with_mesh(
    _io: &IoArgs,
    _image: &Image,
    image_path: &Path,
) -> Result<(Landmarks, Vec<glam::Vec2>)> {
    Err(Error::landmarks(
        image_path,
        "no landmark file given and this build has no face detection: pass the landmark file, or build with \
         --features detect",
    ))
}

/// Landmarks of each image of a sequence, tracked ([`crate::detect::track`]); a frame
/// that fails (unreadable, no face) holds its message and the track restarts after it.
#[cfg(feature = "detect")]
pub fn track_sequence(io: &IoArgs, paths: &[PathBuf]) -> Result<Vec<std::result::Result<Landmarks, String>>> {
    let d = detector(io.models.as_deref())?;
    let mut tracker = crate::detect::track::Tracker::new(&d, io.face);
    let out = paths
        .iter()
        .map(|p| {
            let image = io.read(p, "target frame").map_err(|e| e.to_string())?;
            tracker.next(&image, p).map(|f| f.landmarks()).map_err(|e| e.to_string())
        })
        .collect();
    Ok(out)
}

/// Without the `detect` feature a sequence needs landmark files.
#[cfg(not(feature = "detect"))]
pub fn track_sequence(
    _io: &IoArgs,
    paths: &[PathBuf],
) -> Result<Vec<std::result::Result<Landmarks, String>>> {
    Err(Error::landmarks(
        paths.first().map_or(Path::new("--target"), PathBuf::as_path),
        "no --target-landmarks given and this build has no face detection: pass the landmark pattern, or build \
         with --features detect",
    ))
}

/// The detector for `--models DIR` (or the default folder), loaded once per process.
#[cfg(feature = "detect")]
pub(crate) fn detector(dir: Option<&Path>) -> Result<std::sync::Arc<crate::detect::Detector>> {
    crate::detect::shared(dir)
}

#[cfg(feature = "detect")]
/// Writes 68 (or any number of) points as iBUG .pts, or JSON when the name ends in .json.
pub fn write_points(path: &Path, points: &[glam::Vec2]) -> Result<()> {
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let text = if is_json {
        let pts: Vec<[f32; 2]> = points.iter().map(|p| [p.x, p.y]).collect();
        serde_json::json!({ "points": pts }).to_string() + "\n"
    } else {
        let mut s = format!("version: 1\nn_points: {}\n{{\n", points.len());
        for p in points {
            s.push_str(&format!("{:.3} {:.3}\n", p.x, p.y));
        }
        s + "}\n"
    };
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

#[cfg(feature = "detect")]
/// Draws square dots of side `2r + 1` at `points` in `colour` (values in the image's space).
pub fn draw_points(image: &mut Image, points: &[glam::Vec2], r: i64, colour: [f32; 3]) {
    let (w, h) = (image.width() as i64, image.height() as i64);
    for p in points {
        let (cx, cy) = (p.x.round() as i64, p.y.round() as i64);
        for y in (cy - r).max(0)..=(cy + r).min(h - 1) {
            for x in (cx - r).max(0)..=(cx + r).min(w - 1) {
                image.set(x as usize, y as usize, colour);
            }
        }
    }
}

#[cfg(feature = "detect")]
pub fn run(args: &LandmarksArgs) -> Result<()> {
    let outputs: Vec<&Path> =
        [&args.output, &args.overlay, &args.dense].into_iter().flatten().map(PathBuf::as_path).collect();
    for o in &outputs {
        crate::io::check_output(o, &[&args.image])?;
    }
    let image = args.io.read(&args.image, "image")?;
    let det = detector(args.io.models.as_deref())?;
    let faces = det.faces(&image)?;
    for (i, f) in faces.iter().enumerate() {
        let c = f.face_box.as_ref().map(|b| b.centre).unwrap_or(f.roi.centre);
        eprintln!(
            "cosmetic: {}: face {i}: {:.0} px at ({:.0}, {:.0}), detector score {:.2}, mesh presence {:.2}, IOD {:.1} px",
            args.image.display(),
            f.size(),
            c.x,
            c.y,
            f.face_box.as_ref().map_or(0.0, |b| b.score),
            f.presence,
            f.landmarks().iod()
        );
    }
    if let Some(path) = &args.overlay {
        let mut img = crate::colour::converted(&image, crate::colour::ColourSpace::Srgb);
        let r = ((img.width().max(img.height()) as f32 / 400.0).round() as i64).max(1);
        for f in &faces {
            draw_points(&mut img, &f.mesh, (r - 1).max(0), [0.1, 0.9, 0.2]);
            draw_points(&mut img, f.landmarks().points(), r, [1.0, 0.1, 0.1]);
        }
        crate::io::write_image(
            path,
            &img,
            &crate::io::WriteOptions { eight_bit: true, ..Default::default() },
        )?;
    }
    if args.output.is_none() && args.dense.is_none() {
        if faces.is_empty() {
            return Err(crate::detect::choose(faces, None, &args.image).unwrap_err());
        }
        return Ok(());
    }
    let f = crate::detect::choose(faces, args.io.face, &args.image)?;
    if let Some(path) = &args.output {
        write_points(path, f.landmarks().points())?;
    }
    if let Some(path) = &args.dense {
        let pts: Vec<[f32; 2]> = f.mesh.iter().map(|p| [p.x, p.y]).collect();
        let text = serde_json::json!({ "points": pts }).to_string() + "\n";
        std::fs::write(path, text).map_err(|e| Error::io(path, e))?;
    }
    Ok(())
}

#[cfg(not(feature = "detect"))]
pub fn run(args: &LandmarksArgs) -> Result<()> {
    Err(Error::parameter(format!(
        "`cosmetic landmarks {}`: this build has no face detection: build with --features detect",
        args.image.display()
    )))
}
