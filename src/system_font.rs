//! A sans-serif TrueType font from the operating system, for the app's UI and the study's
//! charts: egui 0.38's and plotters' bundled fonts are not published for these versions, and
//! shipping one would mean vendoring font files.

/// Where common systems keep one (Debian's fonts-dejavu-core first).
const CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/noto/NotoSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\segoeui.ttf",
];

/// The first candidate that exists, read once per process.
pub(crate) fn system_font() -> Option<&'static [u8]> {
    static FONT: std::sync::OnceLock<Option<Vec<u8>>> = std::sync::OnceLock::new();
    FONT.get_or_init(|| CANDIDATES.iter().find_map(|p| std::fs::read(p).ok())).as_deref()
}
