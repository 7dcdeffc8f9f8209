//! The viewer's fonts: egui's own, then, where one is installed, a system font with CJK and
//! other scripts as a fallback, and a box ("tofu") for a character no font has, so that a
//! dataset path or frame name in any script shows instead of panicking the UI.

use std::sync::Arc;

/// System fonts tried as fallbacks, in order; every one found is added.
const FALLBACKS: &[&str] = &[
    "/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc",
    "/usr/share/fonts/noto-cjk/NotoSansCJK-Regular.ttc",
    "/usr/share/fonts/google-noto-cjk/NotoSansCJK-Regular.ttc",
    "/usr/share/fonts/truetype/wqy/wqy-microhei.ttc",
    "/usr/share/fonts/truetype/droid/DroidSansFallbackFull.ttf",
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/System/Library/Fonts/PingFang.ttc",
    "C:\\Windows\\Fonts\\msyh.ttc",
];

/// The largest font file read (CJK collections are about 20 MB).
const MAX_FONT_BYTES: u64 = 64 << 20;

/// Whether `bytes` start like a TrueType, OpenType or TrueType collection file.
fn looks_like_font(bytes: &[u8]) -> bool {
    matches!(
        bytes.get(..4),
        Some(b"\x00\x01\x00\x00" | b"OTTO" | b"ttcf" | b"true")
    )
}

/// Reads the fallback fonts found on this system.
fn fallback_fonts() -> Vec<(String, Vec<u8>)> {
    FALLBACKS
        .iter()
        .filter_map(|p| {
            let path = std::path::Path::new(p);
            let meta = std::fs::metadata(path).ok()?;
            if !meta.is_file() || meta.len() > MAX_FONT_BYTES {
                return None;
            }
            let bytes = std::fs::read(path).ok()?;
            looks_like_font(&bytes).then(|| (format!("fallback:{p}"), bytes))
        })
        .collect()
}

/// Installs egui's fonts plus the system fallbacks on `ctx`, and draws a box for any
/// character none of them has (never a panic).
pub fn install(ctx: &egui::Context) {
    ctx.set_missing_glyph_policy(egui::MissingGlyphPolicy::Tofu);
    let found = fallback_fonts();
    if found.is_empty() {
        return;
    }
    let mut fonts = egui::FontDefinitions::default();
    for (name, bytes) in found {
        fonts
            .font_data
            .insert(name.clone(), Arc::new(egui::FontData::from_owned(bytes)));
        for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
            fonts.families.entry(family).or_default().push(name.clone());
        }
    }
    ctx.set_fonts(fonts);
}

/// The most characters of a name or message laid out; longer text is cut with "…" (a frame
/// name of megabytes would otherwise take the UI minutes and gigabytes to lay out).
pub const MAX_SHOWN_CHARS: usize = 160;

/// `text` as shown: at most [`MAX_SHOWN_CHARS`] characters.
#[must_use]
pub fn shown(text: &str) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(MAX_SHOWN_CHARS) {
        None => std::borrow::Cow::Borrowed(text),
        Some((cut, _)) => std::borrow::Cow::Owned(format!("{}…", &text[..cut])),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_text_is_cut_and_short_text_kept() {
        assert_eq!(super::shown("客厅-1"), "客厅-1");
        let long = "数".repeat(1_000_000);
        let s = super::shown(&long);
        assert_eq!(s.chars().count(), super::MAX_SHOWN_CHARS + 1);
        assert!(s.ends_with('…'));
    }
}
