//! Oracles we did not write: the `exr` crate reading what OIIO wrote (and OIIO reading
//! what `exr` wrote) must be pixel-identical; PNG and TIFF written by the `image` crate
//! must read back through OIIO as value / (2^bits - 1).

mod common;

use common::hdr_image;
use cosmetic_oiio::{read_image, write_image, SampleFormat, WriteOptions};
use exr::prelude::{self as x, f16, WritableImage};

/// All channels of the first layer, by name, as f32 (f16 widened exactly).
fn exr_channels(path: &std::path::Path) -> (usize, usize, Vec<(String, Vec<f32>)>) {
    let image = x::read_all_flat_layers_from_file(path).unwrap();
    let layer = &image.layer_data[0];
    let chans = layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            let v = match &c.sample_data {
                x::FlatSamples::F16(v) => v.iter().map(|h| h.to_f32()).collect(),
                x::FlatSamples::F32(v) => v.clone(),
                x::FlatSamples::U32(v) => v.iter().map(|&u| u as f32).collect(),
            };
            (c.name.to_string(), v)
        })
        .collect();
    (layer.size.width(), layer.size.height(), chans)
}

#[test]
fn exr_crate_reads_what_oiio_wrote_pixel_identical() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["R", "G", "B", "A", "diffuse.R", "diffuse.G", "diffuse.B"];
    let img = hdr_image(&names, 41, 29, 21);
    for half in [false, true] {
        for comp in ["none", "zip", "piz"] {
            let path = dir.path().join(format!("x_{comp}_{half}.exr"));
            write_image(
                &path,
                &img,
                &WriteOptions { half, compression: Some(comp.into()), format: None, bits: None },
            )
            .unwrap();
            let ours = read_image(&path, None).unwrap();
            let (w, h, theirs) = exr_channels(&path);
            assert_eq!((w, h), (41, 29));
            assert_eq!(theirs.len(), names.len());
            for (name, values) in &theirs {
                let c = ours.channel_index(name).unwrap_or_else(|| panic!("OIIO lacks {name}"));
                let n = ours.channels.len();
                for (p, v) in values.iter().enumerate() {
                    assert_eq!(
                        ours.data[p * n + c].to_bits(),
                        v.to_bits(),
                        "{comp} half={half} {name} pixel {p}"
                    );
                }
            }
        }
    }
}

#[test]
fn oiio_reads_what_exr_crate_wrote_pixel_identical() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (33usize, 17usize);
    let mut rng = common::Lcg::new(5);
    let mut mk = |scale: f32| -> Vec<f32> { (0..w * h).map(|_| rng.next_f32() * scale - 0.01).collect() };
    let (r, g, b) = (mk(20.0), mk(1.0), mk(0.001));
    let bh: Vec<f16> = b.iter().map(|&v| f16::from_f32(v)).collect();
    for (enc, label) in [
        (x::Encoding::UNCOMPRESSED, "none"),
        (x::Encoding::FAST_LOSSLESS, "fast"),
        (x::Encoding::SMALL_LOSSLESS, "small"),
    ] {
        let path = dir.path().join(format!("from_exr_{label}.exr"));
        let channels = x::AnyChannels::sort(x::SmallVec::from_vec(vec![
            x::AnyChannel::new("R", x::FlatSamples::F32(r.clone())),
            x::AnyChannel::new("G", x::FlatSamples::F32(g.clone())),
            x::AnyChannel::new("B", x::FlatSamples::F16(bh.clone())),
        ]));
        let layer = x::Layer::new((w, h), x::LayerAttributes::named("main"), enc, channels);
        x::Image::from_layer(layer).write().to_file(&path).unwrap();
        let ours = read_image(&path, None).unwrap();
        assert_eq!((ours.width as usize, ours.height as usize), (w, h));
        for (name, want) in [("R", &r), ("G", &g)] {
            let c = ours.channel_index(name).unwrap();
            for (p, v) in want.iter().enumerate() {
                assert_eq!(ours.data[p * 3 + c].to_bits(), v.to_bits(), "{label} {name} {p}");
            }
        }
        let c = ours.channel_index("B").unwrap();
        for (p, v) in bh.iter().enumerate() {
            assert_eq!(ours.data[p * 3 + c], v.to_f32(), "{label} B {p}");
        }
    }
}

#[test]
fn png_8bit_reads_as_value_over_255() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rgb8.png");
    let (w, h) = (19u32, 11u32);
    let png = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 13) as u8, (y * 23) as u8, ((x + y) * 7) as u8])
    });
    png.save(&path).unwrap();
    let ours = read_image(&path, None).unwrap();
    assert_eq!((ours.width, ours.height), (w, h));
    assert_eq!(ours.channels, ["R", "G", "B"]);
    assert_eq!(ours.sample_format, SampleFormat::U8);
    assert!(ours.sample_format.is_integer());
    for (i, v) in png.as_raw().iter().enumerate() {
        assert!((ours.data[i] - f32::from(*v) / 255.0).abs() <= 1e-7, "sample {i}: {} vs {v}", ours.data[i]);
    }
    assert_eq!(cosmetic_oiio::list_subimages(&path).unwrap()[0].format_name, "png");
}

#[test]
fn tiff_16bit_reads_as_value_over_65535() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rgba16.tif");
    let (w, h) = (13u32, 7u32);
    let tif = image::ImageBuffer::<image::Rgba<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Rgba([(x * 5000) as u16, (y * 9000) as u16, 65535, ((x * y * 777) % 65536) as u16])
    });
    tif.save(&path).unwrap();
    let ours = read_image(&path, None).unwrap();
    assert_eq!(ours.channels, ["R", "G", "B", "A"]);
    assert_eq!(ours.sample_format, SampleFormat::U16);
    for (i, v) in tif.as_raw().iter().enumerate() {
        assert!(
            (ours.data[i] - f32::from(*v) / 65535.0).abs() <= 1e-7,
            "sample {i}: {} vs {v}",
            ours.data[i]
        );
    }
}

#[test]
fn oiio_writes_png_and_tiff_too() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = cosmetic_oiio::ImageData::new(6, 5, &["R", "G", "B"]);
    for (i, v) in img.data.iter_mut().enumerate() {
        *v = (i % 256) as f32 / 255.0;
    }
    for ext in ["png", "tif"] {
        let path = dir.path().join(format!("o.{ext}"));
        write_image(&path, &img, &WriteOptions::default()).unwrap();
        let back = image::open(&path).unwrap().to_rgb32f();
        for (a, b) in back.as_raw().iter().zip(&img.data) {
            // PNG stores what OIIO quantised (8 or 16 bit); TIFF may keep float.
            assert!((a - b).abs() <= 0.5 / 255.0, "{ext}: {a} vs {b}");
        }
    }
}
