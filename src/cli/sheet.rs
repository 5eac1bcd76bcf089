//! `cosmetic sheet`: one face in many styles, a labelled grid (DESIGN.md "Styles"), plus
//! an `index.html` beside it with every image at full size and each style's parameters
//! and metadata (issue 5).
//!
//! B is prepared once ([`TargetFrame`]) and the styles are applied in parallel, at most
//! one style per thread in memory (a folder can hold hundreds). Every file of the set
//! (the full-size PNGs, `index.html`, the sheet) is first written into a staging folder
//! beside the sheet and renamed into place only when all of them are done, so an error
//! (a damaged style, a full disk) leaves nothing behind, and an input is never
//! overwritten.

use super::transfer::{provenance, IoArgs, LookArgs};
use crate::budget::for_each_bounded;
use crate::error::{Error, Result};
use crate::image::{AttrValue, Image};
use crate::io::{self, Format};
use crate::pipeline::{Face, TargetFrame};
use crate::sheet::{face_square, grid, label_of, tile, SheetOptions, ORIGINAL_LABEL};
use crate::sheet_index::{parameter_rows, render, slug, Entry, Page};
use crate::style::{apply_mixed_in, RegionStyles, Style};
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct SheetArgs {
    /// B: the face to show in every style.
    #[arg(long)]
    pub target: PathBuf,
    /// Landmarks of B (default: detected).
    #[arg(long)]
    pub target_landmarks: Option<PathBuf>,
    /// A style to show (repeat: one tile each, labelled with the file name).
    #[arg(long = "style")]
    pub styles: Vec<PathBuf>,
    /// A folder of styles: every `*.style.exr` in it, in name order, after the --style
    /// files (repeatable).
    #[arg(long = "styles", value_name = "DIR")]
    pub style_dirs: Vec<PathBuf>,
    /// The sheet (PNG for clients: sRGB; EXR/TIFF also work). `index.html` and the
    /// full-size images (`STEM.NN-LABEL.png`) are written beside it.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Side of each square tile, pixels.
    #[arg(long, default_value_t = 256)]
    pub cell: usize,
    /// Tiles per row (default: about square).
    #[arg(long)]
    pub columns: Option<usize>,
    /// Leave out the first tile (B without make-up).
    #[arg(long)]
    pub no_original: bool,
    #[command(flatten)]
    pub look: LookArgs,
    #[command(flatten)]
    pub io: IoArgs,
}

/// The style files: `--style` in the order given, then each `--styles` folder's
/// `*.style.exr` in name order.
fn style_files(args: &SheetArgs) -> Result<Vec<PathBuf>> {
    let mut files = args.styles.clone();
    for dir in &args.style_dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        let mut found: Vec<PathBuf> = Vec::new();
        for e in entries {
            let p = e.map_err(|e| Error::io(dir, e))?.path();
            let name = p.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
            if name.ends_with(".style.exr") && !name.starts_with('.') && p.is_file() {
                found.push(p);
            }
        }
        if found.is_empty() {
            return Err(Error::io(
                dir,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "holds no *.style.exr files (make them with `cosmetic style extract`)",
                ),
            ));
        }
        found.sort();
        files.extend(found);
    }
    if files.is_empty() {
        return Err(Error::parameter("a contact sheet needs styles: --style FILE or --styles DIR"));
    }
    Ok(files)
}

/// A folder beside the outputs that receives every file first; [`Staging::commit`]
/// renames them into place, dropping it without commit removes them.
struct Staging {
    dir: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl Staging {
    fn new(dest: &Path, name: &str) -> Result<Staging> {
        if !dest.is_dir() {
            return Err(Error::io(
                dest,
                std::io::Error::new(std::io::ErrorKind::NotFound, "the output folder does not exist"),
            ));
        }
        let dir = dest.join(format!(".{name}.staging-{}", std::process::id()));
        std::fs::create_dir(&dir).map_err(|e| Error::io(&dir, e))?;
        Ok(Staging { dir, dest: dest.to_path_buf(), committed: false })
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Renames `names` (in order) from the staging folder into place.
    fn commit(mut self, names: &[String]) -> Result<()> {
        for n in names {
            let to = self.dest.join(n);
            std::fs::rename(self.dir.join(n), &to).map_err(|e| Error::io(&to, e))?;
        }
        self.committed = true;
        std::fs::remove_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// What one tile contributes: its grid tile and its page entry.
type Done = (Image, Entry);

pub fn run(args: &SheetArgs) -> Result<()> {
    let params = args.look.params()?;
    let options =
        SheetOptions { cell: args.cell, columns: args.columns, include_original: !args.no_original };
    options.validate()?;
    let format = Format::from_path(&args.output)?;
    let files = style_files(args)?;
    let sheet_name = args
        .output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::parameter(format!("-o {} has no file name", args.output.display())))?;
    let stem = args.output.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let dest = match args.output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    // Tile k: B (when shown), then the styles; each with its full-size image name.
    let mut labels: Vec<String> = Vec::new();
    if options.include_original {
        labels.push(ORIGINAL_LABEL.to_string());
    }
    labels.extend(files.iter().map(|p| label_of(p)));
    let width = labels.len().to_string().len().max(2);
    let images: Vec<String> = labels
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let l = if options.include_original && k == 0 { "original" } else { l };
            format!("{stem}.{k:0width$}-{}.png", slug(l))
        })
        .collect();
    let mut inputs: Vec<&Path> = vec![&args.target];
    inputs.extend(args.target_landmarks.as_deref());
    inputs.extend(files.iter().map(PathBuf::as_path));
    let mut outputs: Vec<String> = images.clone();
    outputs.push("index.html".to_string());
    outputs.push(sheet_name.clone());
    for o in &outputs {
        io::check_output(&dest.join(o), &inputs)?;
    }

    let b = args.io.read(&args.target, "target image (B)")?;
    let lb = super::landmarks::resolve_checked(&args.io, args.target_landmarks.as_deref(), &b, &args.target)?;
    let landmarks_label =
        args.target_landmarks.as_ref().map_or_else(|| "detected".to_string(), |p| p.display().to_string());
    let face = Face { image: b, landmarks: lb };
    let frame = TargetFrame::new(&face, &params)?;
    let (w, h) = face.image.dimensions();
    let crop = face_square(&frame.mesh.points, (w, h));
    let staging = Staging::new(&dest, &sheet_name)?;
    // Browsers show 8-bit sRGB: the full-size images are PNGs in the default display space.
    let web = IoArgs { depth: 8, output_space: None, ..args.io.clone() };
    let entry = |k: usize, details: Vec<(String, String)>| Entry {
        label: labels[k].clone(),
        image: images[k].clone(),
        width: w,
        height: h,
        details,
    };
    let offset = usize::from(options.include_original);
    let one = |k: usize| -> Result<Done> {
        if options.include_original && k == 0 {
            web.write(&staging.path(&images[0]), &face.image, &[], Vec::new())?;
            let details = vec![
                ("file".to_string(), args.target.display().to_string()),
                ("landmarks".to_string(), landmarks_label.clone()),
                ("size".to_string(), format!("{w}x{h}")),
            ];
            return Ok((tile(&face.image, crop, options.cell), entry(k, details)));
        }
        let path = &files[k - offset];
        super::check_exists(path, "style file")?;
        let style = Style::read_limited(path, &args.io.limits())?;
        let out = apply_mixed_in(&frame, &RegionStyles::single(&style), &params)?.image;
        let prov = provenance(&params, &[("target", &args.target), ("style", path)]);
        web.write(&staging.path(&images[k]), &out, &[], prov)?;
        let details = vec![
            ("file".to_string(), path.display().to_string()),
            ("canonical resolution".to_string(), format!("{0}x{0}", style.resolution)),
            ("working space".to_string(), style.working_space.name().to_string()),
            ("source before (A)".to_string(), style.source_before.clone()),
            ("source after (A*)".to_string(), style.source_after.clone()),
        ];
        Ok((tile(&out, crop, options.cell), entry(k, details)))
    };
    let n = labels.len();
    let results: Mutex<Vec<Option<Result<Done>>>> = Mutex::new((0..n).map(|_| None).collect());
    let failed = AtomicBool::new(false);
    // At most one style per thread in memory (src/budget.rs).
    for_each_bounded(n, rayon::current_num_threads(), |k| {
        if failed.load(Ordering::Relaxed) {
            return;
        }
        let r = one(k);
        if r.is_err() {
            failed.store(true, Ordering::Relaxed);
        }
        results.lock().expect("results")[k] = Some(r);
    });
    let mut tiles: Vec<(String, Image)> = Vec::with_capacity(n);
    let mut entries: Vec<Entry> = Vec::with_capacity(n);
    let mut first_error = None;
    for (k, r) in results.into_inner().expect("results").into_iter().enumerate() {
        match r {
            Some(Ok((t, e))) => {
                tiles.push((labels[k].clone(), t));
                entries.push(e);
            }
            Some(Err(e)) => {
                first_error.get_or_insert(e);
            }
            None => {}
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    let sheet = grid(&tiles, &options)?;
    let mut prov = provenance(&params, &[("target", &args.target)]);
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    prov.push(("cosmetic/styles".to_string(), AttrValue::TextList(names)));
    args.io.write(&staging.path(&sheet_name), &sheet, &[], prov)?;

    let target_name = args.target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut summary = vec![
        ("target (B)".to_string(), args.target.display().to_string()),
        ("landmarks".to_string(), landmarks_label),
        ("styles".to_string(), files.len().to_string()),
        ("made by".to_string(), format!("cosmetic {}", env!("CARGO_PKG_VERSION"))),
    ];
    summary.extend(parameter_rows(&params));
    let page = Page {
        title: format!("{target_name} in {} styles", files.len()),
        sheet: sheet_name.clone(),
        sheet_embeddable: matches!(format, Format::Png | Format::Jpeg),
        summary,
        entries,
    };
    let index = staging.path("index.html");
    std::fs::write(&index, render(&page)).map_err(|e| Error::io(dest.join("index.html"), e))?;
    // The sheet last: once it is there, everything it refers to is.
    staging.commit(&outputs)
}
