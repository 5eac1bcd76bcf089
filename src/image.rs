//! The working image model: scene-linear `f32`, planar-free interleaved RGB with an
//! optional alpha plane, the colour space it is encoded in, and the attributes read
//! from its file (kept on the way through, DESIGN.md "Interfaces").
//!
//! One concrete contiguous type (as imageproc's `definitions.rs` chooses) keeps the
//! hot loops simple; a single-channel [`Plane`] holds masks, mattes and solver fields.

use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use rayon::prelude::*;

/// A single-channel `f32` raster (masks, alpha, one colour channel, solver fields).
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl Plane {
    /// A plane filled with `value`.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        Plane { width, height, data: vec![value; width * height] }
    }

    /// A plane of zeros.
    pub fn zeros(width: usize, height: usize) -> Self {
        Self::filled(width, height, 0.0)
    }

    /// Wraps a row-major buffer; `None` when the length does not match.
    pub fn from_vec(width: usize, height: usize, data: Vec<f32>) -> Option<Self> {
        (data.len() == width * height).then_some(Plane { width, height, data })
    }

    /// A plane computed from a function of pixel coordinates.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Plane { width, height, data }
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: f32) {
        self.data[y * self.width + x] = v;
    }
}

/// One attribute carried from an input file to the output (EXR header attributes,
/// PNG text chunks): name and a textual or numeric value.
#[derive(Clone, Debug, PartialEq)]
pub enum AttrValue {
    Text(String),
    Float(f64),
    Int(i64),
    /// Vectors and matrices (2, 3, 9 or 16 values), row-major.
    Floats(Vec<f64>),
    /// A rational number (numerator, denominator), e.g. frames per second.
    Rational(i32, u32),
    /// A list of strings.
    TextList(Vec<String>),
    /// Integer arrays of a type the other variants do not cover (SMPTE time and key
    /// codes, integer vectors), with the type's name as OpenImageIO spells it
    /// (`timecode`, `keycode`, `int[2]`, ...) so they are written back as they were read.
    Ints {
        type_name: String,
        values: Vec<i64>,
    },
}

/// Attributes of an image, in file order.
pub type Attributes = Vec<(String, AttrValue)>;

/// A scene-linear (or, before conversion, encoded) float RGB image with optional alpha.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    width: usize,
    height: usize,
    rgb: Vec<[f32; 3]>,
    alpha: Option<Vec<f32>>,
    /// The colour space the RGB values are encoded in.
    pub space: ColourSpace,
    /// Attributes read from the file, carried through to the output.
    pub attributes: Attributes,
    /// Where the pixels sit in the file's coordinate space: data-window origin and the
    /// display window (EXR), so a plate leaves with the windows it came with.
    pub windows: Option<Windows>,
}

/// EXR data and display windows, in the file's integer pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Windows {
    /// Top-left of the data window (the first pixel of this image).
    pub data_origin: [i32; 2],
    /// Display window as `[x_min, y_min, width, height]`.
    pub display: [i32; 4],
}

impl Image {
    /// A black image in `space`.
    pub fn new(width: usize, height: usize, space: ColourSpace) -> Self {
        Image {
            width,
            height,
            rgb: vec![[0.0; 3]; width * height],
            alpha: None,
            space,
            attributes: Vec::new(),
            windows: None,
        }
    }

    /// Wraps a row-major RGB buffer; an error when the length does not match.
    pub fn from_rgb(width: usize, height: usize, rgb: Vec<[f32; 3]>, space: ColourSpace) -> Result<Self> {
        if rgb.len() != width * height {
            return Err(Error::parameter(format!(
                "pixel buffer holds {} pixels, {}x{} needs {}",
                rgb.len(),
                width,
                height,
                width * height
            )));
        }
        Ok(Image { width, height, rgb, alpha: None, space, attributes: Vec::new(), windows: None })
    }

    /// An image computed from a function of pixel coordinates.
    pub fn from_fn(
        width: usize,
        height: usize,
        space: ColourSpace,
        f: impl Fn(usize, usize) -> [f32; 3],
    ) -> Self {
        let mut rgb = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                rgb.push(f(x, y));
            }
        }
        Image { width, height, rgb, alpha: None, space, attributes: Vec::new(), windows: None }
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    pub fn dimensions(&self) -> (usize, usize) {
        (self.width, self.height)
    }
    pub fn len(&self) -> usize {
        self.rgb.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rgb.is_empty()
    }
    pub fn pixels(&self) -> &[[f32; 3]] {
        &self.rgb
    }
    pub fn pixels_mut(&mut self) -> &mut [[f32; 3]] {
        &mut self.rgb
    }
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.rgb[y * self.width + x]
    }
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: [f32; 3]) {
        self.rgb[y * self.width + x] = v;
    }
    pub fn alpha(&self) -> Option<&[f32]> {
        self.alpha.as_deref()
    }
    /// Attaches (or removes) an alpha plane; an error when its size does not match.
    pub fn set_alpha(&mut self, alpha: Option<Vec<f32>>) -> Result<()> {
        if let Some(a) = &alpha {
            if a.len() != self.rgb.len() {
                return Err(Error::parameter("alpha plane size does not match the image"));
            }
        }
        self.alpha = alpha;
        Ok(())
    }

    /// One channel (0 = R, 1 = G, 2 = B) as a plane.
    pub fn channel(&self, c: usize) -> Plane {
        Plane { width: self.width, height: self.height, data: self.rgb.par_iter().map(|p| p[c]).collect() }
    }

    /// Replaces one channel from a plane of the same size.
    pub fn set_channel(&mut self, c: usize, plane: &Plane) {
        debug_assert_eq!(plane.data.len(), self.rgb.len());
        self.rgb.par_iter_mut().zip(plane.data.par_iter()).for_each(|(p, v)| p[c] = *v);
    }

    /// Rec.709 luminance of every pixel as a plane (DESIGN.md "Mapping": ε, S).
    pub fn luminance(&self) -> Plane {
        Plane {
            width: self.width,
            height: self.height,
            data: self.rgb.iter().map(|p| crate::colour::luminance(*p)).collect(),
        }
    }

    /// Multiplies every RGB value by `k` (exposure).
    pub fn scaled(&self, k: f32) -> Image {
        let mut out = self.clone();
        for p in &mut out.rgb {
            for v in p.iter_mut() {
                *v *= k;
            }
        }
        out
    }

    /// The first non-finite value as `(x, y, channel)`, if any.
    pub fn find_nonfinite(&self) -> Option<(usize, usize, usize)> {
        self.rgb.iter().enumerate().find_map(|(i, p)| {
            p.iter().position(|v| !v.is_finite()).map(|c| (i % self.width, i / self.width, c))
        })
    }

    /// Replaces non-finite values by 0 and returns how many there were.
    pub fn fix_nonfinite(&mut self) -> usize {
        let mut n = 0;
        for p in &mut self.rgb {
            for v in p.iter_mut() {
                if !v.is_finite() {
                    *v = 0.0;
                    n += 1;
                }
            }
        }
        n
    }
}
