//! Prints the subimages, layers and attributes of image files (a small `iinfo -v`).
//!
//! ```text
//! cargo run -p cosmetic-oiio --example oiio_info -- FILE...
//! ```
fn main() {
    let files: Vec<String> = std::env::args().skip(1).collect();
    if files.is_empty() {
        eprintln!("usage: oiio_info FILE...");
        std::process::exit(2);
    }
    let mut failed = false;
    for f in &files {
        match cosmetic_oiio::list_subimages(f) {
            Err(e) => {
                eprintln!("{e}");
                failed = true;
            }
            Ok(subs) => {
                for s in subs {
                    println!(
                        "{f} [{}] {:?} {} {:?} data {:?} display {:?}",
                        s.index, s.name, s.format_name, s.sample_format, s.data_window, s.display_window
                    );
                    for l in s.layers() {
                        println!("  layer '{}': {}", l.name, l.channels.join(", "));
                    }
                    match cosmetic_oiio::read_subimage(f, s.index) {
                        Ok(img) => {
                            for (n, v) in &img.attributes {
                                println!("  {n} = {v:?}");
                            }
                        }
                        Err(e) => {
                            eprintln!("  {e}");
                            failed = true;
                        }
                    }
                }
            }
        }
    }
    std::process::exit(i32::from(failed));
}
