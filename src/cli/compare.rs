//! `cosmetic compare`: prints the statistics of [`crate::compare`] as one JSON line.

use super::{check_exists, parse_origin};
use crate::colour::{converted, ColourSpace};
use crate::compare::{score, to_json};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::io::{read_image, ReadOptions};
use crate::landmarks::{read_landmarks, Origin};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image to score.
    pub result: PathBuf,
    /// The reference (ground truth). With --case, defaults to CASE/truth.exr.
    pub reference: Option<PathBuf>,
    /// Landmarks of the face (the face mask is jaw + brows). With --case, CASE/B.pts.
    #[arg(long)]
    pub landmarks: Option<PathBuf>,
    /// A synthetic case folder (truth.exr, B.exr, B.pts, case.json): prints every
    /// statistic `evaluate.py` prints.
    #[arg(long)]
    pub case: Option<PathBuf>,
    /// Landmark origin (0 = pixel centres, 1 = classic iBUG).
    #[arg(long, default_value = "0", value_parser = parse_origin)]
    pub landmark_origin: Origin,
    /// Refuse images with more pixels than this.
    #[arg(long, default_value_t = crate::limits::DEFAULT_MAX_PIXELS)]
    pub max_pixels: usize,
    /// Refuse reads whose estimated memory exceeds this many GiB (default: the machine's
    /// physical memory).
    #[arg(long, value_name = "GIB", value_parser = crate::limits::parse_gib)]
    pub max_memory: Option<u64>,
}

fn load_linear(path: &Path, args: &CompareArgs) -> Result<Image> {
    check_exists(path, "image")?;
    let options = ReadOptions {
        max_pixels: Some(args.max_pixels),
        max_memory: args.max_memory,
        ..ReadOptions::default()
    };
    let img = read_image(path, &options)?;
    // A NaN would drop out of the means and an Inf make the JSON unreadable: refuse them.
    if let Some((x, y, c)) = img.find_nonfinite() {
        return Err(Error::pixels(
            path,
            format!(
                "pixel ({x}, {y}) channel {} is {}: compare scores finite images only (transfer's \
                 --fix-nonfinite repairs an input)",
                ["R", "G", "B"][c],
                img.get(x, y)[c]
            ),
        ));
    }
    Ok(converted(&img, ColourSpace::LinRec709))
}

pub fn run(args: &CompareArgs) -> Result<()> {
    let result = load_linear(&args.result, args)?;
    let (truth_path, lm_path, b, case, name) = match &args.case {
        Some(dir) => {
            let case_path = dir.join("case.json");
            check_exists(&case_path, "case.json")?;
            let text = std::fs::read_to_string(&case_path).map_err(|e| Error::io(&case_path, e))?;
            let case: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| Error::decoding(&case_path, e.to_string()))?;
            let b = load_linear(&dir.join("B.exr"), args)?;
            let name = dir.file_name().map(|n| n.to_string_lossy().to_string());
            (
                args.reference.clone().unwrap_or_else(|| dir.join("truth.exr")),
                args.landmarks.clone().unwrap_or_else(|| dir.join("B.pts")),
                Some(b),
                Some(case),
                name,
            )
        }
        None => (
            args.reference.clone().ok_or_else(|| Error::parameter("give a REFERENCE image or --case DIR"))?,
            args.landmarks
                .clone()
                .ok_or_else(|| Error::parameter("give --landmarks of the face (or --case DIR)"))?,
            None,
            None,
            None,
        ),
    };
    let truth = load_linear(&truth_path, args)?;
    if result.dimensions() != truth.dimensions() {
        return Err(Error::parameter(format!(
            "{} is {}x{} but the reference {} is {}x{}: compare images of one size",
            args.result.display(),
            result.width(),
            result.height(),
            truth_path.display(),
            truth.width(),
            truth.height()
        )));
    }
    check_exists(&lm_path, "landmark file")?;
    let lm = read_landmarks(&lm_path, args.landmark_origin, Some(truth.dimensions()))?;
    let stats = score(&result, &truth, &lm, b.as_ref(), case.as_ref())?;
    println!("{}", to_json(name.as_deref(), &stats));
    Ok(())
}
