//! The contact sheet's HTML index (issue 5: "an `index.html` beside it with the
//! full-size images and each style's parameters"): a static page, no scripts, that a
//! client opens from the folder. Every text that comes from a file (labels, paths,
//! style metadata) is HTML-escaped ([`escape`]); every file reference is
//! percent-encoded ([`url_path`]) and then escaped, so no file name can inject markup.

use crate::masks::Region;
use crate::pipeline::Params;

/// One image on the page: a tile of the sheet at full size, with what made it.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The label drawn under the tile (the style's file name without `.style.exr`).
    pub label: String,
    /// The full-size image, relative to the page.
    pub image: String,
    pub width: usize,
    pub height: usize,
    /// Name/value pairs shown under the image (the style file's metadata).
    pub details: Vec<(String, String)>,
}

/// The whole page.
#[derive(Clone, Debug, PartialEq)]
pub struct Page {
    pub title: String,
    /// The sheet image, relative to the page; embedded when a browser shows it (PNG,
    /// JPEG), otherwise linked.
    pub sheet: String,
    pub sheet_embeddable: bool,
    /// Name/value pairs about the run (target, landmarks, version).
    pub summary: Vec<(String, String)>,
    pub entries: Vec<Entry>,
}

/// `text` with the five HTML-special characters replaced by entities (valid in text
/// and in double- or single-quoted attribute values).
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A relative file name as a URL path: every byte outside RFC 3986's unreserved set
/// (`A–Z a–z 0–9 - . _ ~`) percent-encoded, so `#`, `?`, `%` and spaces in a name still
/// name the file.
pub fn url_path(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// A file-name-safe form of a label: ASCII letters, digits, `-`, `_` kept, anything
/// else `_`, at most 48 characters, never empty.
pub fn slug(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .take(48)
        .collect();
    if s.is_empty() {
        "style".to_string()
    } else {
        s
    }
}

/// The parameters of a sheet as name/value pairs: amount, texture, cover per region
/// (paper Eq. 1–3), then the rest of [`Params`].
pub fn parameter_rows(params: &Params) -> Vec<(String, String)> {
    let mut rows = Vec::new();
    for (region, p) in Region::ALL.iter().zip(params.regions()) {
        rows.push((
            format!("{} amount / texture / cover", region.name()),
            format!("{} / {} / {}", p.amount, p.texture, p.cover),
        ));
    }
    rows.push(("appearance correction".into(), format!("{:?}", params.appearance)));
    rows.push(("cosmetic map ε / range".into(), format!("{} / {}", params.map.epsilon, params.map.range)));
    rows.push(("interpolation".into(), format!("{:?}", params.interpolation)));
    rows.push(("working space".into(), params.working_space.name().to_string()));
    rows.push(("pre-processing".into(), format!("{:?}", params.prep)));
    rows
}

fn table(out: &mut String, rows: &[(String, String)]) {
    out.push_str("<table>\n");
    for (k, v) in rows {
        out.push_str(&format!("<tr><th>{}</th><td>{}</td></tr>\n", escape(k), escape(v)));
    }
    out.push_str("</table>\n");
}

/// The page as HTML5.
pub fn render(page: &Page) -> String {
    let mut out = String::new();
    out.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    out.push_str(&format!("<title>{}</title>\n", escape(&page.title)));
    out.push_str(
        "<style>\nbody{font-family:sans-serif;background:#111;color:#ddd;margin:1em}\n\
         a{color:#9cf}\ntable{border-collapse:collapse;margin:.5em 0}\n\
         th,td{text-align:left;padding:.1em .6em;vertical-align:top;font-size:90%}\n\
         th{color:#aaa;font-weight:normal}\nimg{max-width:100%;height:auto}\n\
         figure{margin:1.5em 0;border-top:1px solid #333;padding-top:1em}\n\
         figcaption{font-size:130%;margin:.3em 0}\n</style>\n</head>\n<body>\n",
    );
    out.push_str(&format!("<h1>{}</h1>\n", escape(&page.title)));
    table(&mut out, &page.summary);
    let sheet = escape(&url_path(&page.sheet));
    if page.sheet_embeddable {
        out.push_str(&format!(
            "<p><a href=\"{sheet}\"><img class=\"sheet\" src=\"{sheet}\" alt=\"contact sheet\"></a></p>\n"
        ));
    } else {
        out.push_str(&format!("<p>Contact sheet: <a href=\"{sheet}\">{}</a></p>\n", escape(&page.sheet)));
    }
    out.push_str("<nav><ol>\n");
    for (k, e) in page.entries.iter().enumerate() {
        out.push_str(&format!("<li><a href=\"#image-{k}\">{}</a></li>\n", escape(&e.label)));
    }
    out.push_str("</ol></nav>\n");
    for (k, e) in page.entries.iter().enumerate() {
        let src = escape(&url_path(&e.image));
        out.push_str(&format!(
            "<figure id=\"image-{k}\">\n<figcaption>{}</figcaption>\n<a href=\"{src}\"><img src=\"{src}\" \
             width=\"{}\" height=\"{}\" alt=\"{}\"></a>\n",
            escape(&e.label),
            e.width,
            e.height,
            escape(&e.label)
        ));
        table(&mut out, &e.details);
        out.push_str("</figure>\n");
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_and_names() {
        assert_eq!(escape(r#"a<b>&"c"'d"#), "a&lt;b&gt;&amp;&quot;c&quot;&#39;d");
        assert_eq!(url_path("sheet.01-a b#?%.png"), "sheet.01-a%20b%23%3F%25.png");
        assert_eq!(url_path("é"), "%C3%A9");
        assert_eq!(slug("Evening <red> 2"), "Evening__red__2");
        assert_eq!(slug(""), "style");
        assert_eq!(slug(&"x".repeat(100)).len(), 48);
    }

    #[test]
    fn the_page_escapes_every_text() {
        let page = Page {
            title: "B <&> in 1 style".into(),
            sheet: "my sheet.png".into(),
            sheet_embeddable: true,
            summary: vec![("target".into(), "<script>".into())],
            entries: vec![Entry {
                label: "<img src=x onerror=alert(1)>".into(),
                image: "s.01-_img.png".into(),
                width: 4,
                height: 3,
                details: vec![("source".into(), "\"quoted\" & <b>".into())],
            }],
        };
        let html = render(&page);
        assert!(!html.contains("<script>") && !html.contains("<img src=x") && !html.contains("<b>"));
        assert!(html.contains("&lt;img src=x onerror=alert(1)&gt;"), "{html}");
        assert!(html.contains("src=\"my%20sheet.png\""), "{html}");
        assert!(html.contains("width=\"4\" height=\"3\""), "{html}");
        assert_eq!(html.matches("<figure").count(), 1);
    }
}
