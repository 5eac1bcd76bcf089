//! Bad input gets an error with OCIO's message, never a crash or an abort.

use cosmetic_ocio::{Config, Error, Optimization, COSMETIC_CONFIG};
use std::io::Write;

fn write_temp(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".ocio").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

#[test]
fn garbage_config_file_is_an_error() {
    let f = write_temp("this is: [not, an OCIO config\n\t:::");
    let e = Config::from_file(f.path()).unwrap_err();
    assert!(matches!(e, Error::Config { .. }), "{e:?}");
    assert!(e.to_string().contains(&f.path().display().to_string()), "{e}");
    eprintln!("garbage: {e}");
}

#[test]
fn truncated_config_file_is_an_error() {
    // Cut in the middle of a colour space's matrix.
    let cut = COSMETIC_CONFIG.find("from_scene_reference: !<MatrixTransform>").unwrap() + 60;
    let f = write_temp(&COSMETIC_CONFIG[..cut]);
    let e = Config::from_file(f.path()).unwrap_err();
    eprintln!("truncated: {e}");
    assert!(!e.to_string().is_empty());
}

#[test]
fn empty_config_file_is_an_error() {
    let f = write_temp("");
    assert!(Config::from_file(f.path()).is_err());
}

#[test]
fn missing_config_file_is_an_error() {
    let e = Config::from_file("/nonexistent/dir/config.ocio").unwrap_err();
    eprintln!("missing: {e}");
    assert!(e.to_string().contains("config.ocio"), "{e}");
}

#[test]
fn role_naming_an_unknown_space_fails_to_load_or_validate() {
    let yaml = COSMETIC_CONFIG.replace("scene_linear: lin_rec709", "scene_linear: no_such_space");
    match Config::from_yaml(&yaml) {
        Err(e) => eprintln!("bad role (load): {e}"),
        Ok(c) => {
            let e = c.validate().unwrap_err();
            eprintln!("bad role (validate): {e}");
        }
    }
}

#[test]
fn unknown_colour_space_is_an_error() {
    let config = Config::cosmetic().unwrap();
    let e = config.processor("srgb", "no_such_space").unwrap_err();
    assert!(matches!(e, Error::UnknownColourSpace(_)), "{e:?}");
    assert!(e.to_string().contains("no_such_space"), "{e}");
    let e = config.resolve("nope").unwrap_err();
    assert!(matches!(e, Error::UnknownColourSpace(_)), "{e:?}");
    assert!(matches!(config.processor("srgb\0x", "raw").unwrap_err(), Error::InvalidArgument(_)));
}

#[test]
fn missing_lut_is_an_error_when_the_processor_is_made() {
    let yaml = COSMETIC_CONFIG.replace(
        "    isdata: true\n",
        "    isdata: true\n  - !<ColorSpace>\n    name: lut_space\n    isdata: false\n    \
         to_scene_reference: !<FileTransform> {src: does_not_exist.cube, interpolation: linear}\n",
    );
    let config = Config::from_yaml(&yaml).unwrap();
    let e = config.processor("lut_space", "lin_rec709").and_then(|p| p.cpu(Optimization::None)).unwrap_err();
    eprintln!("missing LUT: {e}");
    assert!(matches!(e, Error::MissingFile(_) | Error::Ocio(_)), "{e:?}");
    assert!(e.to_string().contains("does_not_exist.cube"), "{e}");
    // The shim's error slot was cleared: the next good call succeeds.
    config.processor("srgb", "acescg").unwrap();
}

#[test]
fn from_env_needs_ocio_and_loads_it() {
    // The only test in this binary that touches $OCIO.
    std::env::remove_var("OCIO");
    assert!(matches!(Config::from_env().unwrap_err(), Error::EnvNotSet));
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/cosmetic.ocio");
    std::env::set_var("OCIO", path);
    let config = Config::from_env().unwrap();
    assert_eq!(config.name().unwrap(), "cosmetic");
    assert!(config.origin().contains("cosmetic.ocio"));
    std::env::set_var("OCIO", "/nonexistent/config.ocio");
    assert!(Config::from_env().is_err());
    std::env::remove_var("OCIO");
}

#[test]
fn file_and_embedded_config_agree() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/cosmetic.ocio");
    let a = Config::from_file(path).unwrap();
    let b = Config::cosmetic().unwrap();
    a.validate().unwrap();
    assert_eq!(a.colour_spaces().unwrap(), b.colour_spaces().unwrap());
    assert_eq!(a.roles().unwrap(), b.roles().unwrap());
}
