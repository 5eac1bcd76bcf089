//! EXR written by OIIO and read back by OIIO: float and half, ZIP / PIZ / none,
//! windows, metadata, named layers and multi-part files.

mod common;

use common::{hdr_image, to_half};
use cosmetic_oiio::{
    list_subimages, read_image, write_image, write_subimages, AttrValue, Error, SampleFormat, WriteOptions,
};

const COMPRESSIONS: [&str; 3] = ["none", "zip", "piz"];

#[test]
fn float_and_half_round_trip_for_each_compression() {
    let dir = tempfile::tempdir().unwrap();
    let img = hdr_image(&["R", "G", "B", "A"], 37, 23, 1);
    for half in [false, true] {
        for comp in COMPRESSIONS {
            let path = dir.path().join(format!("rt_{comp}_{half}.exr"));
            let opts = WriteOptions { half, compression: Some(comp.into()), format: None, bits: None };
            write_image(&path, &img, &opts).unwrap();
            let back = read_image(&path, None).unwrap();
            assert_eq!((back.width, back.height), (37, 23));
            assert_eq!(back.data_window, img.data_window, "{comp} half={half}");
            assert_eq!(back.display_window, img.display_window, "{comp} half={half}");
            assert_eq!(back.sample_format, if half { SampleFormat::Half } else { SampleFormat::Float });
            assert_eq!(back.attribute("compression").and_then(AttrValue::as_str), Some(comp));
            // Channels by name (OIIO may order them as it likes).
            for (c, name) in img.channels.iter().enumerate() {
                let bc = back.channel_index(name).unwrap_or_else(|| panic!("no channel {name}"));
                for p in 0..(37 * 23) {
                    let want = img.data[p * 4 + c];
                    let want = if half { to_half(want) } else { want };
                    let got = back.data[p * back.channels.len() + bc];
                    assert_eq!(got.to_bits(), want.to_bits(), "{comp} half={half} pixel {p} channel {name}");
                }
            }
        }
    }
}

#[test]
fn metadata_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("meta.exr");
    let mut img = hdr_image(&["R", "G", "B"], 8, 6, 2);
    let matrix: Vec<f32> = (0..16).map(|i| i as f32 * 0.5 - 3.0).collect();
    let chroma = vec![0.7347f32, 0.2653, 0.0, 1.0, 0.0001, -0.077, 0.32168, 0.33767];
    let attrs = [
        ("cosmetic:params", AttrValue::String("gamma=0.8 beta=1.2".into())),
        ("cosmetic:frame", AttrValue::Int(1001)),
        ("cosmetic:amount", AttrValue::Float(0.75)),
        ("cosmetic:lambda", AttrValue::Double(0.125)),
        ("worldToCamera", AttrValue::Floats { type_name: "matrix".into(), values: matrix.clone() }),
        ("chromaticities", AttrValue::Floats { type_name: "float[8]".into(), values: chroma.clone() }),
        ("Software", AttrValue::String("cosmetic test".into())),
    ];
    for (n, v) in &attrs {
        img.set_attribute(n, v.clone());
    }
    write_image(&path, &img, &WriteOptions::default()).unwrap();
    let back = read_image(&path, None).unwrap();
    for (n, v) in &attrs {
        let got =
            back.attribute(n).unwrap_or_else(|| panic!("attribute {n} lost; have {:?}", back.attributes));
        assert_eq!(got, v, "attribute {n}");
    }
    // Reading a file and writing it again keeps every attribute (provenance kept).
    let path2 = dir.path().join("meta2.exr");
    write_image(&path2, &back, &WriteOptions::default()).unwrap();
    let again = read_image(&path2, None).unwrap();
    for (n, v) in &back.attributes {
        if n == "oiio:subimages" {
            continue;
        }
        assert_eq!(again.attribute(n), Some(v), "attribute {n} after a second write");
    }
}

#[test]
fn named_layers_are_read_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("aovs.exr");
    let names =
        ["R", "G", "B", "diffuse.R", "diffuse.G", "diffuse.B", "specular.R", "specular.G", "specular.B"];
    let img = hdr_image(&names, 16, 9, 3);
    write_image(&path, &img, &WriteOptions { half: true, ..Default::default() }).unwrap();

    let subs = list_subimages(&path).unwrap();
    assert_eq!(subs.len(), 1);
    let layers: Vec<String> = subs[0].layers().into_iter().map(|l| l.name).collect();
    for want in ["", "diffuse", "specular"] {
        assert!(layers.iter().any(|l| l == want), "layer '{want}' missing from {layers:?}");
    }

    for (layer, offset) in [("diffuse", 3), ("specular", 6), ("", 0)] {
        let got = read_image(&path, Some(layer)).unwrap();
        assert_eq!(got.channels, ["R", "G", "B"], "layer {layer}");
        for p in 0..(16 * 9) {
            for c in 0..3 {
                let want = to_half(img.data[p * names.len() + offset + c]);
                assert_eq!(got.data[p * 3 + c], want, "layer {layer} pixel {p} channel {c}");
            }
        }
    }

    let e = read_image(&path, Some("emission")).unwrap_err();
    assert!(matches!(e, Error::LayerNotFound { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("emission") && msg.contains("diffuse") && msg.contains("aovs.exr"), "{msg}");
}

#[test]
fn multi_part_exr_parts_are_subimages() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("parts.exr");
    let mut beauty = hdr_image(&["R", "G", "B", "A"], 12, 7, 4);
    beauty.name = Some("beauty".into());
    let mut diffuse = hdr_image(&["diffuse.R", "diffuse.G", "diffuse.B"], 12, 7, 5);
    diffuse.name = Some("diffuse".into());
    let mut mask = hdr_image(&["Y"], 5, 4, 6);
    mask.name = Some("mask".into());
    // OpenEXR wants one display window for all parts; OIIO's message says so.
    let e = write_subimages(&path, &[beauty.clone(), mask.clone()], &WriteOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Write { .. }) && e.to_string().contains("displayWindow"), "{e}");
    assert!(!path.exists(), "a failed write left {path:?}");
    mask.display_window = beauty.display_window;
    write_subimages(&path, &[beauty.clone(), diffuse.clone(), mask.clone()], &WriteOptions::default())
        .unwrap();

    let subs = list_subimages(&path).unwrap();
    let names: Vec<_> = subs.iter().map(|s| s.name.clone().unwrap_or_default()).collect();
    assert_eq!(names, ["beauty", "diffuse", "mask"]);
    assert_eq!(subs[2].data_window.width, 5);

    let d = read_image(&path, Some("diffuse")).unwrap();
    assert_eq!(d.name.as_deref(), Some("diffuse"));
    assert_eq!(d.channels, ["R", "G", "B"]);
    assert_eq!(d.data, diffuse.data);
    let m = read_image(&path, Some("mask")).unwrap();
    assert_eq!((m.width, m.height, m.data.clone()), (5, 4, mask.data.clone()));
    let b = cosmetic_oiio::read_subimage(&path, 0).unwrap();
    assert_eq!(b.channels.len(), 4);
    assert!(cosmetic_oiio::read_subimage(&path, 3).is_err());
}

#[test]
fn write_format_overrides_extension() {
    // The core writes `out.exr.tmp` and renames it: the writer must not depend on the name.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.exr.tmp");
    let img = hdr_image(&["R", "G", "B"], 4, 4, 7);
    let opts = WriteOptions { format: Some("openexr".into()), ..Default::default() };
    write_image(&path, &img, &opts).unwrap();
    let final_path = dir.path().join("out.exr");
    std::fs::rename(&path, &final_path).unwrap();
    assert_eq!(read_image(&final_path, None).unwrap().data, img.data);
}

#[test]
fn invalid_image_data_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = hdr_image(&["R", "G", "B"], 4, 4, 8);
    img.data.pop();
    let e = write_image(dir.path().join("bad.exr"), &img, &WriteOptions::default()).unwrap_err();
    assert!(matches!(e, Error::InvalidData(_)), "{e:?}");
    assert!(!dir.path().join("bad.exr").exists());
    let mut img = hdr_image(&["R"], 4, 4, 9);
    img.attributes.push(("m".into(), AttrValue::Floats { type_name: "matrix".into(), values: vec![0.0; 3] }));
    assert!(matches!(
        write_image(dir.path().join("bad2.exr"), &img, &WriteOptions::default()),
        Err(Error::InvalidData(_))
    ));
    // Two subimages into a format that holds one.
    let img = hdr_image(&["R", "G", "B"], 4, 4, 10);
    let e = write_subimages(dir.path().join("two.png"), &[img.clone(), img], &WriteOptions::default())
        .unwrap_err();
    assert!(matches!(e, Error::Unsupported { .. }), "{e:?}");
}

#[test]
fn reads_and_writes_run_in_parallel_threads() {
    // Every call opens its own ImageInput/ImageOutput, and errors are kept per thread:
    // threads never see each other's files or messages.
    let dir = tempfile::tempdir().unwrap();
    std::thread::scope(|s| {
        for t in 0..4u64 {
            let dir = dir.path();
            s.spawn(move || {
                for k in 0..5u64 {
                    let img = hdr_image(&["R", "G", "B"], 20, 10, t * 100 + k);
                    let path = dir.join(format!("t{t}_{k}.exr"));
                    write_image(&path, &img, &WriteOptions::default()).unwrap();
                    assert_eq!(read_image(&path, None).unwrap().data, img.data);
                    let bad = dir.join(format!("bad{t}_{k}.exr"));
                    std::fs::write(&bad, b"x").unwrap();
                    let e = read_image(&bad, None).unwrap_err().to_string();
                    assert!(e.contains(&format!("bad{t}_{k}.exr")), "{e}");
                }
            });
        }
    });
}

#[test]
fn half_files_read_and_write_as_half_without_conversion() {
    use cosmetic_oiio::{f16, read_image_as_stored, ImageData, StoredImage};
    let dir = tempfile::tempdir().unwrap();
    let img = hdr_image(&["R", "G", "B", "A"], 37, 23, 5);
    for comp in COMPRESSIONS {
        let opts = WriteOptions { half: true, compression: Some(comp.into()), format: None, bits: None };
        // Half samples in: written as they are, read back bit for bit.
        let mut halves = ImageData::<f16>::zeroed(img.width, img.height, &["R", "G", "B", "A"]);
        halves.data = img.data.iter().map(|&v| f16::from_f32(v)).collect();
        halves.data_window = img.data_window;
        halves.display_window = img.display_window;
        let path = dir.path().join(format!("h_{comp}.exr"));
        write_image(&path, &halves, &opts).unwrap();
        let StoredImage::Half(back) = read_image_as_stored(&path, None).unwrap() else {
            panic!("{comp}: a half file must come back as half")
        };
        assert_eq!((back.data_window, back.display_window), (img.data_window, img.display_window));
        let order: Vec<usize> = halves.channels.iter().map(|c| back.channel_index(c).unwrap()).collect();
        for (p, px) in halves.data.chunks_exact(4).enumerate() {
            for (c, v) in px.iter().enumerate() {
                assert_eq!(
                    back.data[p * 4 + order[c]].to_bits(),
                    v.to_bits(),
                    "{comp} pixel {p} channel {c}"
                );
            }
        }
        // The same file as f32 (OIIO converting) is the exact widening of those halves.
        let floats = read_image(&path, None).unwrap();
        let widened: Vec<f32> = back.data.iter().map(|h| h.to_f32()).collect();
        assert_eq!(
            floats.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            widened.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        // f32 samples written as half round like f16::from_f32 (nearest even).
        let path32 = dir.path().join(format!("f_{comp}.exr"));
        write_image(&path32, &img, &opts).unwrap();
        let StoredImage::Half(back32) = read_image_as_stored(&path32, None).unwrap() else {
            panic!("half file")
        };
        assert_eq!(back32.data, back.data, "{comp}: OIIO's float -> half equals f16::from_f32");
    }
    // A float file, and a file mixing half and float channels, come back as f32.
    let path = dir.path().join("float.exr");
    write_image(&path, &img, &WriteOptions::default()).unwrap();
    assert!(matches!(read_image_as_stored(&path, None).unwrap(), StoredImage::Float(_)));
    let mut mixed = exr::prelude::Image::from_channels(
        (4, 2),
        exr::prelude::SpecificChannels::rgba(|_: exr::math::Vec2<usize>| {
            (f16::from_f32(0.5), f16::from_f32(0.25), f16::from_f32(2.0), 0.123_456_79_f32)
        }),
    );
    mixed.layer_data.encoding = exr::prelude::Encoding::UNCOMPRESSED;
    let path = dir.path().join("mixed.exr");
    exr::prelude::WritableImage::write(&mixed).to_file(&path).unwrap();
    match read_image_as_stored(&path, None).unwrap() {
        StoredImage::Float(d) => {
            let a = d.channel_index("A").unwrap();
            assert_eq!(d.data[a], 0.123_456_79_f32, "float alpha kept exactly");
        }
        StoredImage::Half(_) => panic!("a float channel must not be read as half"),
    }
}
