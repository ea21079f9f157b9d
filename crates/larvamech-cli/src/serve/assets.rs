//! The page and everything it loads, embedded in the binary: nothing is fetched from anywhere
//! at run time. The files live in `web/` at the repository root; uPlot is vendored there.

/// `(URL path, content type, bytes)` of every asset.
pub const FILES: &[(&str, &str, &[u8])] = &[
    (
        "/",
        "text/html; charset=utf-8",
        include_bytes!("../../../../web/index.html"),
    ),
    (
        "/app.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../../../web/app.js"),
    ),
    (
        "/style.css",
        "text/css; charset=utf-8",
        include_bytes!("../../../../web/style.css"),
    ),
    (
        "/vendor/uPlot.iife.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../../../web/vendor/uPlot.iife.min.js"),
    ),
    (
        "/vendor/uPlot.min.css",
        "text/css; charset=utf-8",
        include_bytes!("../../../../web/vendor/uPlot.min.css"),
    ),
];

/// The asset at `path`.
pub fn get(path: &str) -> Option<(&'static str, &'static [u8])> {
    let path = if path == "/index.html" { "/" } else { path };
    FILES
        .iter()
        .find(|(p, _, _)| *p == path)
        .map(|(_, ct, bytes)| (*ct, *bytes))
}

/// The presets offered by the page: `(id, title, TOML)`, one per figure of the paper.
pub const PRESETS: &[(&str, &str, &str)] = &[
    (
        "fig4a",
        "Fig. 4A: passive wave from a compressed head segment",
        include_str!("../../../../examples/fig4a_passive_wave.toml"),
    ),
    (
        "fig4c",
        "Fig. 4C: the passive wave with viscous damping (ζ = 0.25)",
        include_str!("../../../../web/presets/fig4c_damped_wave.toml"),
    ),
    (
        "fig5a",
        "Fig. 5A: frictionless body driven at the tail near resonance",
        include_str!("../../../../web/presets/fig5a_driven_resonance.toml"),
    ),
    (
        "fig6",
        "Fig. 6: crawling sustained by local positive feedback (β = 0.105, d = 0.1)",
        include_str!("../../../../examples/fig6_positive_feedback.toml"),
    ),
    (
        "fig7b",
        "Fig. 7B: feedback without a muscle limit (β = 0.2)",
        include_str!("../../../../web/presets/fig7b_unsaturated_feedback.toml"),
    ),
];
