//! Readers for iBUG `.pts` and JSON (`{"points": [[x, y], ...]}`) landmark files.

use super::{Landmarks, N_POINTS};
use crate::error::{Error, Result};
use glam::Vec2;
use std::path::Path;

/// Which pixel convention a landmark file uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Origin {
    /// 0-based pixel centres (the centre of the top-left pixel is 0,0).
    #[default]
    ZeroBased,
    /// 1-based, as the original iBUG 300-W files (menpo subtracts 1 on import).
    OneBased,
}

/// Reads a `.pts` or `.json` landmark file and checks that every point lies inside a
/// `width`×`height` image (pass `None` to skip the bounds check).
pub fn read_landmarks(path: &Path, origin: Origin, bounds: Option<(usize, usize)>) -> Result<Landmarks> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_landmarks(&text, path, origin, bounds)
}

/// [`read_landmarks`] of a file's text (`path` names it in errors and, by its `.json`
/// extension, picks the JSON reader; text starting with `{` and naming `"points"` is
/// JSON too).
pub fn parse_landmarks(
    text: &str,
    path: &Path,
    origin: Origin,
    bounds: Option<(usize, usize)>,
) -> Result<Landmarks> {
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"))
        || text.trim_start().starts_with('{') && text.contains("\"points\"");
    let mut pts = if is_json { parse_json(text, path)? } else { parse_pts(text, path)? };
    if origin == Origin::OneBased {
        for p in &mut pts {
            *p -= Vec2::ONE;
        }
    }
    validate(&pts, path, bounds)?;
    Ok(Landmarks::new(pts).expect("validated"))
}

/// Parses the iBUG text format: optional `version:` / `n_points:` header, then
/// `{`, one `x y` pair per line, `}`.
pub fn parse_pts(text: &str, path: &Path) -> Result<Vec<Vec2>> {
    let open = text
        .find('{')
        .ok_or_else(|| Error::landmarks(path, "not an iBUG .pts file: no '{' opening the point list"))?;
    let close = text[open..]
        .find('}')
        .map(|i| i + open)
        .ok_or_else(|| Error::landmarks(path, "truncated .pts file: no '}' closing the point list"))?;
    let mut declared = None;
    for line in text[..open].lines() {
        if let Some(v) = line.trim().strip_prefix("n_points:") {
            declared =
                Some(v.trim().parse::<usize>().map_err(|_| {
                    Error::landmarks(path, format!("n_points '{}' is not a number", v.trim()))
                })?);
        }
    }
    let mut pts = Vec::new();
    for (i, line) in text[open + 1..close].lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        let mut num = |what: &str| -> Result<f32> {
            let s = it.next().ok_or_else(|| {
                Error::landmarks(path, format!("point line {} ('{line}') has no {what} value", i + 1))
            })?;
            s.parse::<f32>()
                .map_err(|_| Error::landmarks(path, format!("point line {}: '{s}' is not a number", i + 1)))
        };
        let x = num("x")?;
        let y = num("y")?;
        pts.push(Vec2::new(x, y));
    }
    if let Some(n) = declared {
        if n != pts.len() {
            return Err(Error::landmarks(
                path,
                format!("header says n_points: {n} but the file lists {} points", pts.len()),
            ));
        }
    }
    Ok(pts)
}

/// Parses `{"points": [[x, y], ...]}`.
pub fn parse_json(text: &str, path: &Path) -> Result<Vec<Vec2>> {
    #[derive(serde::Deserialize)]
    struct File {
        points: Vec<Vec<f64>>,
    }
    let f: File = serde_json::from_str(text).map_err(|e| {
        Error::landmarks(path, format!("not a landmark JSON file ({{\"points\": [[x, y], ...]}}): {e}"))
    })?;
    f.points
        .iter()
        .enumerate()
        .map(|(i, p)| match p.as_slice() {
            [x, y, ..] => Ok(Vec2::new(*x as f32, *y as f32)),
            _ => Err(Error::landmarks(path, format!("point {i} has {} coordinates, needs 2", p.len()))),
        })
        .collect()
}

fn validate(pts: &[Vec2], path: &Path, bounds: Option<(usize, usize)>) -> Result<()> {
    if pts.len() != N_POINTS {
        return Err(Error::landmarks(
            path,
            format!("has {} points; the iBUG 300-W layout needs exactly {N_POINTS}", pts.len()),
        ));
    }
    if let Some(i) = pts.iter().position(|p| !p.is_finite()) {
        return Err(Error::landmarks(path, format!("point {i} is not finite ({:?})", pts[i])));
    }
    if let Some((w, h)) = bounds {
        let (wf, hf) = (w as f32, h as f32);
        if let Some(i) = pts.iter().position(|p| p.x < -0.5 || p.y < -0.5 || p.x > wf - 0.5 || p.y > hf - 0.5)
        {
            return Err(Error::landmarks(
                path,
                format!(
                    "point {i} at ({:.1}, {:.1}) lies outside the {w}x{h} image: is this the landmark file of \
                     this image (and 0-based)?",
                    pts[i].x, pts[i].y
                ),
            ));
        }
    }
    Ok(())
}
