//! Automatic faces and landmarks (issue 8): MediaPipe's BlazeFace detector and Face Mesh
//! (Apache-2.0, models/README.md), read from their TFLite files by our own flatbuffer
//! reader ([`tflite`]) and run on `tract-core` ([`graph`], which explains the choice).
//!
//! Pipeline ([`Detector::faces`]): the image letterboxed to 128² in [−1, 1] → BlazeFace
//! boxes ([`blazeface`]); a crop 1.5 × the box's long side, turned level with the eyes,
//! at 192² in [0, 1] → 468 mesh points mapped back ([`facemesh`]); a second pass on a
//! crop 1.4 × the first pass's mesh, averaged with the same crop seen in a mirror
//! ([`mirror`]); 68 iBUG points by our table ([`mesh68`]). When the whole image
//! gives no face (the short-range detector misses faces under ~12 px of its 128 input)
//! it runs on overlapping tiles. [`Detector::track`] runs only the mirrored pair of
//! mesh passes, from the last frame's points, for sequences.

pub mod blazeface;
pub mod crop;
pub mod direct;
pub mod facemesh;
pub mod graph;
pub mod mesh68;
pub mod mirror;
pub mod models;
pub mod pool;
pub mod prelu;
pub mod tflite;
pub mod track;

use crate::error::{Error, Result};
use crate::image::Image;
use crate::landmarks::Landmarks;
use crop::Crop;
use facemesh::FaceBox;
use glam::Vec2;
use graph::Net;
use std::path::Path;

/// Smallest face box side, in image pixels, that landmarks are computed for.
pub const MIN_FACE_PX: f32 = 40.0;
/// A second face at least this fraction of the largest one's size makes the default
/// choice ambiguous (`--face N` then says which).
pub const AMBIGUOUS_RATIO: f32 = 0.8;

/// One face: its detector box (if it came from the detector), the crop of its last mesh
/// pass, the 468 mesh points and the mesh model's presence score.
#[derive(Clone, Debug)]
pub struct FaceFit {
    pub face_box: Option<FaceBox>,
    pub roi: Crop,
    pub mesh: Vec<Vec2>,
    pub presence: f32,
}

impl FaceFit {
    /// The 68 iBUG points ([`mesh68::MESH_TO_68`]).
    pub fn landmarks(&self) -> Landmarks {
        Landmarks::new(mesh68::points_68(&self.mesh)).expect("68 finite points")
    }

    /// Size of the face: the long side of its detector box, or of its mesh crop /
    /// [`facemesh::MESH_ROI_SCALE`].
    pub fn size(&self) -> f32 {
        match &self.face_box {
            Some(b) => b.long_side(),
            None => self.roi.side / facemesh::MESH_ROI_SCALE,
        }
    }
}

/// The two nets, loaded once.
pub struct Detector {
    detector: Net,
    mesh: Net,
    anchors: Vec<Vec2>,
}

impl std::fmt::Debug for Detector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Detector").finish_non_exhaustive()
    }
}

fn run_err(what: &str) -> impl Fn(tract_core::internal::TractError) -> Error + '_ {
    move |e| Error::unsupported(Path::new(what), format!("running the network: {e:#}"))
}

impl Detector {
    /// Loads and checks both models from `dir` (see [`models::models_dir`]).
    pub fn load(dir: &Path) -> Result<Self> {
        let detector = models::load_net(dir, &models::DETECTOR)?;
        let mesh = models::load_net(dir, &models::MESH)?;
        for (net, n, file) in
            [(&detector, blazeface::INPUT, &models::DETECTOR), (&mesh, facemesh::INPUT, &models::MESH)]
        {
            if net.input_shape != [1, n, n, 3] {
                return Err(Error::unsupported(
                    dir.join(file.name),
                    format!("model input is {:?}, expected [1, {n}, {n}, 3]", net.input_shape),
                ));
            }
        }
        Ok(Detector { detector, mesh, anchors: blazeface::anchors() })
    }

    /// BlazeFace on one square crop; boxes in image pixels.
    fn detect_in(&self, image: &Image, crop: &Crop) -> Result<Vec<blazeface::Detection>> {
        let input = crop.sample(image, blazeface::INPUT, -1.0, 1.0);
        let out = self.detector.run(&input).map_err(run_err(models::DETECTOR.name))?;
        let (reg, scores) = match (out.first(), out.get(1)) {
            (Some(a), Some(b))
                if a.len() == blazeface::N_ANCHORS * blazeface::N_REG && b.len() == blazeface::N_ANCHORS =>
            {
                (a, b)
            }
            (Some(b), Some(a))
                if a.len() == blazeface::N_ANCHORS * blazeface::N_REG && b.len() == blazeface::N_ANCHORS =>
            {
                (a, b)
            }
            _ => {
                return Err(Error::unsupported(
                    Path::new(models::DETECTOR.name),
                    "detector outputs are not 896×16 boxes and 896 scores",
                ))
            }
        };
        Ok(blazeface::decode(reg, scores, &self.anchors)
            .into_iter()
            .map(|d| blazeface::Detection {
                centre: crop.to_image(d.centre),
                size: d.size * crop.side,
                keypoints: d.keypoints.map(|k| crop.to_image(k)),
                score: d.score,
            })
            .collect())
    }

    /// Face boxes in `image`, largest first: the whole image letterboxed, and, when that
    /// finds nothing, overlapping square tiles of half and then a quarter of the short side.
    pub fn detect(&self, image: &Image) -> Result<Vec<FaceBox>> {
        let (w, h) = image.dimensions();
        let mut dets = self.detect_in(image, &Crop::whole(w, h))?;
        let mut tile = w.min(h) as f32 / 2.0;
        for _level in 0..2 {
            if !dets.is_empty() || tile < blazeface::INPUT as f32 {
                break;
            }
            let step = tile / 2.0;
            let nx = ((w as f32 - tile) / step).ceil().max(0.0) as usize + 1;
            let ny = ((h as f32 - tile) / step).ceil().max(0.0) as usize + 1;
            let mut all = Vec::new();
            for ty in 0..ny {
                for tx in 0..nx {
                    let x0 = (tx as f32 * step).min((w as f32 - tile).max(0.0));
                    let y0 = (ty as f32 * step).min((h as f32 - tile).max(0.0));
                    let c = Crop {
                        centre: Vec2::new(x0 + tile / 2.0 - 0.5, y0 + tile / 2.0 - 0.5),
                        side: tile,
                        angle: 0.0,
                    };
                    all.extend(self.detect_in(image, &c)?);
                }
            }
            dets = blazeface::weighted_nms(all);
            tile /= 2.0;
        }
        let mut boxes: Vec<FaceBox> = dets
            .into_iter()
            .map(|d| FaceBox {
                centre: d.centre,
                size: d.size,
                eyes: facemesh::eyes_of(&d.keypoints),
                score: d.score,
            })
            .collect();
        boxes.sort_by(|a, b| (b.size.x * b.size.y).total_cmp(&(a.size.x * a.size.y)));
        Ok(boxes)
    }

    /// One mesh pass on `roi`.
    pub fn mesh_in(&self, image: &Image, roi: Crop) -> Result<FaceFit> {
        self.run_mesh(&roi.sample(image, facemesh::INPUT, 0.0, 1.0), roi, false)
    }

    /// The mesh on `roi` averaged with the mesh of the crop seen in a mirror: one sampling,
    /// the model run on it and on its columns reversed, the mirror run's points reflected
    /// back (`x → 1 − x` in the crop) and relabelled by [`mirror::MESH_MIRROR`] (its vertex
    /// `j` is the face's vertex `MESH_MIRROR[j]`). The model's errors on a face and on its
    /// mirror image are not the same, so their mean is the better estimate (module docs of
    /// [`mirror`]: the inner-51 error, leave-one-face-out, 3.51 → 3.29 % of the IOD).
    /// Presence is the lower of the two runs'.
    pub fn mesh_with_mirror(&self, image: &Image, roi: Crop) -> Result<FaceFit> {
        let input = roi.sample(image, facemesh::INPUT, 0.0, 1.0);
        let mirrored = crop::mirrored(&input, facemesh::INPUT);
        let direct = self.run_mesh(&input, roi, false)?;
        let seen = self.run_mesh(&mirrored, roi, true)?;
        let mesh = direct
            .mesh
            .iter()
            .zip(mirror::MESH_MIRROR)
            .map(|(p, j)| (*p + seen.mesh[usize::from(j)]) * 0.5)
            .collect();
        Ok(FaceFit { face_box: None, roi, mesh, presence: direct.presence.min(seen.presence) })
    }

    /// The mirror run of [`Detector::mesh_with_mirror`] alone, its points reflected back but
    /// labelled as the model labelled them in the mirror image: what
    /// `examples/mesh_mirror_pairs.rs` pairs the vertices from.
    pub fn mesh_in_mirror_raw(&self, image: &Image, roi: Crop) -> Result<FaceFit> {
        let input = roi.sample(image, facemesh::INPUT, 0.0, 1.0);
        self.run_mesh(&crop::mirrored(&input, facemesh::INPUT), roi, true)
    }

    /// The mesh model on a sampled crop `input` of `roi` (`mirrored`: its columns reversed).
    fn run_mesh(&self, input: &[f32], roi: Crop, mirrored: bool) -> Result<FaceFit> {
        let out = self.mesh.run(input).map_err(run_err(models::MESH.name))?;
        let pts = out.iter().find(|o| o.len() == facemesh::N_MESH * 3);
        let flag = out.iter().find(|o| o.len() == 1);
        let (Some(pts), Some(flag)) = (pts, flag) else {
            return Err(Error::unsupported(
                Path::new(models::MESH.name),
                "mesh outputs are not 468×3 points and a score",
            ));
        };
        let (mesh, presence) = facemesh::decode(pts, flag[0], &roi, mirrored);
        Ok(FaceFit { face_box: None, roi, mesh, presence })
    }

    /// Mesh from a detector box: one pass on the box's crop, sampled coarsely
    /// ([`Crop::sample_coarse`]: its points only place the next crop; 0.8 ms of ~20 here),
    /// then the pass with its mirror ([`Detector::mesh_with_mirror`]) on the crop from the
    /// first pass's points.
    pub fn fit_box(&self, image: &Image, b: &FaceBox) -> Result<FaceFit> {
        let roi = facemesh::roi_from_box(b);
        let first = self.run_mesh(&roi.sample_coarse(image, facemesh::INPUT, 0.0, 1.0), roi, false)?;
        let mut second = self.mesh_with_mirror(image, facemesh::roi_from_mesh(&first.mesh))?;
        if second.presence < first.presence.min(facemesh::PRESENCE_THRESHOLD) {
            second = first;
        }
        second.face_box = Some(b.clone());
        Ok(second)
    }

    /// Every face in `image`, largest first.
    pub fn faces(&self, image: &Image) -> Result<Vec<FaceFit>> {
        self.detect(image)?.iter().map(|b| self.fit_box(image, b)).collect()
    }

    /// The face to use in `image`, as [`choose`] picks it (`path` names the image in
    /// errors), with only that face fitted: the detector's boxes are chosen from, so a
    /// frame with several faces costs the detector and one fit ([`Detector::fit_box`]), not
    /// one fit per face. The same fit as `choose(self.faces(image)?, ..)`: a fit's size is
    /// its box's.
    pub fn face(&self, image: &Image, choice: Option<usize>, path: &Path) -> Result<FaceFit> {
        let boxes = self.detect(image)?;
        let sizes: Vec<f32> = boxes.iter().map(FaceBox::long_side).collect();
        let i = choose_index(&sizes, choice, path)?;
        self.fit_box(image, &boxes[i])
    }

    /// Tracking: the mesh from the previous frame's points, without the detector; `None`
    /// when the mesh model says the face is lost (presence under the threshold).
    pub fn track(&self, image: &Image, previous: &[Vec2]) -> Result<Option<FaceFit>> {
        let fit = self.mesh_with_mirror(image, facemesh::roi_from_mesh(previous))?;
        Ok((fit.presence >= facemesh::PRESENCE_THRESHOLD).then_some(fit))
    }
}

/// The detector for the models folder `dir` (`None`: [`models::models_dir`]'s default),
/// loaded once per process and shared; a folder that failed to load is tried again on
/// the next call (so models fetched later are found).
pub fn shared(dir: Option<&Path>) -> Result<std::sync::Arc<Detector>> {
    use std::sync::{Arc, Mutex, OnceLock};
    type Cache = Mutex<Option<(std::path::PathBuf, Arc<Detector>)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let dir = models::models_dir(dir);
    let mut guard = CACHE.get_or_init(|| Mutex::new(None)).lock().unwrap_or_else(|e| e.into_inner());
    if let Some((d, det)) = guard.as_ref() {
        if *d == dir {
            return Ok(det.clone());
        }
    }
    let det = Arc::new(Detector::load(&dir)?);
    *guard = Some((dir, det.clone()));
    Ok(det)
}

/// Which face to use: `Some(n)` is the n-th largest (0-based); `None` the largest, refused
/// when another is nearly as large ([`AMBIGUOUS_RATIO`]). Also refuses no face and faces
/// too small for landmarks ([`MIN_FACE_PX`]). `path` names the image in errors.
pub fn choose(mut faces: Vec<FaceFit>, choice: Option<usize>, path: &Path) -> Result<FaceFit> {
    let sizes: Vec<f32> = faces.iter().map(FaceFit::size).collect();
    let i = choose_index(&sizes, choice, path)?;
    Ok(faces.swap_remove(i))
}

/// [`choose`] on the faces' sizes (largest first): the index to use.
pub(crate) fn choose_index(sizes: &[f32], choice: Option<usize>, path: &Path) -> Result<usize> {
    if sizes.is_empty() {
        return Err(Error::landmarks(
            path,
            "no face found (the detector needs a roughly frontal face at least 40 px wide): give a landmark file",
        ));
    }
    let n = sizes.len();
    let i = match choice {
        Some(i) if i >= n => {
            return Err(Error::parameter(format!(
                "--face {i}: {} has {n} face{} (0 = largest)",
                path.display(),
                if n == 1 { "" } else { "s" }
            )))
        }
        Some(i) => i,
        None => {
            if n > 1 && sizes[1] >= AMBIGUOUS_RATIO * sizes[0] {
                return Err(Error::landmarks(
                    path,
                    format!(
                        "{n} faces of similar size found ({:.0} px and {:.0} px): choose one with --face N (0 = \
                         largest; `cosmetic landmarks {}` lists them) or give a landmark file",
                        sizes[0],
                        sizes[1],
                        path.display()
                    ),
                ));
            }
            0
        }
    };
    if sizes[i] < MIN_FACE_PX {
        return Err(Error::landmarks(
            path,
            format!(
                "face {i} is too small for landmarks ({:.0} px; needs at least {MIN_FACE_PX:.0} px): use a larger \
                 image or give a landmark file",
                sizes[i]
            ),
        ));
    }
    Ok(i)
}
