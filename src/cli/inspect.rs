//! `cosmetic inspect`: what a transfer computed, written into a folder (issue 3, item 5;
//! DESIGN.md "Interfaces"). It takes the same inputs as `transfer`. Every item is a float
//! EXR (the data, in the working space or as raw values) with an 8-bit PNG preview
//! beside it:
//!
//! | item | frame | preview |
//! |---|---|---|
//! | `cosmetic_map` | B's | `127 + 128 (C − 1)` per channel: 1 is mid-grey, as the paper's Fig. 3 offsets its maps by +127 |
//! | `before_warped`, `after_warped` | B's | sRGB |
//! | `amount`, `mask_face`, `mask_skin`, `mask_eyes`, `mask_lips`, `mask_brows` | B's | value × 255 |
//! | `specular_examples` | B's | where the map was filled: A's and A*'s highlights, A's features, and A's and A*'s brows and lashes (`--hair auto`) |
//! | `{before,after,target}_prepared` | own | the image the mapping used: de-haired, diffuse, de-featured (sRGB) |
//! | `{before,after,target}_specular_mask`, `_specular`, `_local_diffuse` | own | soft highlight mask; the specular layer split off; the local diffuse colour the test measured against (sRGB) |
//! | `{before,after,target}_hair_alpha`, `_hair_colour` | own | brow/lash α and hair colour F (`--hair auto`) |
//! | `{before,after,target}_melanin`, `_hemoglobin` | own | pigment densities, previews stretched between their 1st and 99th percentiles |
//! | `before_feature_spots` | A's | A's located moles and freckles (the map is filled there) |
//! | `target_feature_spots` | B's | B's features taken out and put back with `--keep-features` |
//! | `result` | B's | B* (in the working space; sRGB preview) |
//!
//! The pre-processing of each face in its own frame is run again here, with the
//! transfer's parameters, so the transfer itself keeps nothing it does not need.

use super::transfer::{compute, TransferInputs};
use crate::colour::{converted, in_space, ColourSpace};
use crate::error::{Error, Result};
use crate::image::{Image, Plane};
use crate::io::{self, WriteOptions};
use crate::pipeline::Detailed;
use crate::prepare::{prepare_pair, prepare_target, Prepared};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct InspectArgs {
    #[command(flatten)]
    pub inputs: TransferInputs,
    /// Folder to write the inspection images into (created when missing).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// How an item is previewed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Linear colour: converted to sRGB.
    Colour,
    /// A weight in [0, 1]: value × 255.
    Mask,
    /// The cosmetic map: `127 + 128 (C − 1)` (paper Fig. 3).
    Map,
    /// A density: stretched between its 1st and 99th percentiles (non-zero pixels).
    Density,
}

/// One inspection image.
struct Item {
    name: String,
    image: Image,
    kind: Kind,
}

fn grey(p: &Plane) -> Image {
    Image::from_rgb(p.width(), p.height(), p.data().iter().map(|v| [*v; 3]).collect(), ColourSpace::Raw)
        .expect("size")
}

fn item(name: impl Into<String>, image: Image, kind: Kind) -> Item {
    Item { name: name.into(), image, kind }
}

/// The items of a transfer in B's frame ([`Detailed`]).
fn detailed_items(d: &Detailed) -> Vec<Item> {
    let mut map = d.map.clone();
    map.space = ColourSpace::Raw;
    let mut items = vec![
        item("cosmetic_map", map, Kind::Map),
        item("before_warped", d.before_warped.clone(), Kind::Colour),
        item("after_warped", d.after_warped.clone(), Kind::Colour),
        item("amount", grey(&d.amount), Kind::Mask),
        item("mask_face", grey(&d.masks.face), Kind::Mask),
        item("mask_skin", grey(&d.masks.skin), Kind::Mask),
        item("mask_eyes", grey(&d.masks.eyes), Kind::Mask),
        item("mask_lips", grey(&d.masks.lips), Kind::Mask),
        item("mask_brows", grey(&d.masks.brows), Kind::Mask),
    ];
    let optional = [
        ("specular_examples", &d.specular_examples, Kind::Mask),
        ("specular_target", &d.specular_target, Kind::Mask),
        ("hair_alpha", &d.hair_alpha, Kind::Mask),
        ("features_target", &d.features_target, Kind::Mask),
        ("melanin", &d.melanin, Kind::Density),
        ("hemoglobin", &d.hemoglobin, Kind::Density),
    ];
    for (name, p, kind) in optional {
        if let Some(p) = p {
            items.push(item(name, grey(p), kind));
        }
    }
    items
}

/// The items of one face's pre-processing, in its own frame.
fn prepared_items(label: &str, p: &Prepared) -> Vec<Item> {
    let mut items = vec![item(format!("{label}_prepared"), p.image.clone(), Kind::Colour)];
    if let Some(s) = &p.specular {
        items.push(item(format!("{label}_specular_mask"), grey(&s.mask), Kind::Mask));
        items.push(item(format!("{label}_specular"), s.specular.clone(), Kind::Colour));
        items.push(item(format!("{label}_local_diffuse"), s.local_diffuse.clone(), Kind::Colour));
    }
    if let Some(m) = &p.hair {
        items.push(item(format!("{label}_hair_alpha"), grey(&m.alpha), Kind::Mask));
        items.push(item(format!("{label}_hair_colour"), m.foreground.clone(), Kind::Colour));
    }
    if let Some(f) = &p.features {
        items.push(item(format!("{label}_melanin"), grey(&f.melanin), Kind::Density));
        items.push(item(format!("{label}_hemoglobin"), grey(&f.hemoglobin), Kind::Density));
    }
    if let Some(h) = &p.feature_holes {
        items.push(item(format!("{label}_feature_spots"), grey(h), Kind::Mask));
    }
    if let Some(l) = &p.feature_layer {
        items.push(item(format!("{label}_feature_spots"), grey(l.spots()), Kind::Mask));
    }
    items
}

/// The 8-bit preview of an item (values in [0, 1], written as they are).
fn preview(it: &Item) -> Image {
    let (w, h) = it.image.dimensions();
    let px: Vec<[f32; 3]> = match it.kind {
        Kind::Colour => converted(&it.image, ColourSpace::Srgb).pixels().to_vec(),
        Kind::Mask => it.image.pixels().iter().map(|p| p.map(|v| v.clamp(0.0, 1.0))).collect(),
        // Paper Fig. 3: "pixel values have been offset by +127 for better display".
        Kind::Map => it
            .image
            .pixels()
            .iter()
            .map(|p| p.map(|c| ((127.0 + 128.0 * (c - 1.0)) / 255.0).clamp(0.0, 1.0)))
            .collect(),
        Kind::Density => {
            let mut v: Vec<f32> =
                it.image.pixels().iter().map(|p| p[0]).filter(|v| *v != 0.0 && v.is_finite()).collect();
            let (lo, hi) = if v.len() < 2 {
                (0.0, 1.0)
            } else {
                let n = v.len() - 1;
                let lo = *v.select_nth_unstable_by(n / 100, f32::total_cmp).1;
                let hi = *v.select_nth_unstable_by(n - n / 100, f32::total_cmp).1;
                (lo, if hi > lo { hi } else { lo + 1.0 })
            };
            it.image.pixels().iter().map(|p| [((p[0] - lo) / (hi - lo)).clamp(0.0, 1.0); 3]).collect()
        }
    };
    Image::from_rgb(w, h, px, ColourSpace::Raw).expect("size")
}

/// Refuses an inspection folder that is a file, before any work.
pub fn check_folder(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::parameter(format!(
            "{} is a file: the inspection output names a folder to write into",
            dir.display()
        )));
    }
    Ok(())
}

/// The two files of an item in `dir`: `NAME.exr` (data) and `NAME.png` (preview).
fn item_paths(dir: &Path, name: &str) -> [PathBuf; 2] {
    [dir.join(format!("{name}.exr")), dir.join(format!("{name}.png"))]
}

/// Refuses, before anything is written, when one of the files `items` would make in
/// `dir` is one of `inputs` (DESIGN.md "Interfaces": an input is never overwritten).
fn check_items(dir: &Path, items: &[Item], inputs: &[&Path]) -> Result<()> {
    for it in items {
        for p in item_paths(dir, &it.name) {
            io::check_not_input(&p, inputs).map_err(|_| {
                Error::parameter(format!(
                    "the inspection would write {} over an input (an input is never overwritten): \
                     choose another inspection folder",
                    p.display()
                ))
            })?;
        }
    }
    Ok(())
}

/// Writes `items` into `dir` (created): `NAME.exr` (float, ZIP) and `NAME.png` (8-bit),
/// after [`check_items`].
fn write_items(dir: &Path, items: &[Item], inputs: &[&Path]) -> Result<()> {
    check_items(dir, items, inputs)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let png = WriteOptions { eight_bit: true, ..WriteOptions::default() };
    for it in items {
        let [exr, png_path] = item_paths(dir, &it.name);
        io::write_image(&exr, &it.image, &WriteOptions::default())?;
        io::write_image(&png_path, &preview(it), &png)?;
    }
    Ok(())
}

/// What `transfer --inspect DIR` writes: the items in B's frame, made once, checked
/// against the inputs before the transfer's own output is written.
pub struct DetailedInspection(Vec<Item>);

impl DetailedInspection {
    /// The items of `d`, refused when one would overwrite an input in `dir`.
    pub fn checked(dir: &Path, d: &Detailed, inputs: &[&Path]) -> Result<DetailedInspection> {
        let items = detailed_items(d);
        check_items(dir, &items, inputs)?;
        Ok(DetailedInspection(items))
    }

    /// Writes the items into `dir`.
    pub fn write(&self, dir: &Path, inputs: &[&Path]) -> Result<()> {
        write_items(dir, &self.0, inputs)
    }
}

pub fn run(args: &InspectArgs) -> Result<()> {
    let dir = &args.output;
    check_folder(dir)?;
    let c = compute(&args.inputs)?;
    // B's own items come below with A's and A*'s (`target_*`): not twice.
    let of_b = ["specular_target", "hair_alpha", "features_target", "melanin", "hemoglobin"];
    let mut items: Vec<Item> =
        detailed_items(&c.detailed).into_iter().filter(|i| !of_b.contains(&i.name.as_str())).collect();
    // Each face's pre-processing in its own frame, as the transfer ran it.
    let ws = c.params.working_space;
    let [fa, fas, fb] = &c.faces;
    let (a, a_star, b) = (in_space(&fa.image, ws), in_space(&fas.image, ws), in_space(&fb.image, ws));
    let pair = prepare_pair(&a, &fa.landmarks, &a_star, &fas.landmarks, &c.params.prep, &c.trimaps)?;
    let target = prepare_target(&b, &fb.landmarks, &c.params.prep, c.trimaps.target.as_ref(), None)?;
    for (label, p) in [("before", &pair.before), ("after", &pair.after), ("target", &target)] {
        items.extend(prepared_items(label, p));
    }
    items.push(item("result", converted(&c.detailed.image, ws), Kind::Colour));
    write_items(dir, &items, &args.inputs.files())?;
    eprintln!(
        "cosmetic: wrote {} inspection images (EXR data, PNG previews) into {}",
        items.len(),
        dir.display()
    );
    Ok(())
}
