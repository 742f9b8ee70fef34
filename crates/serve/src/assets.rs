//! The page's files, compiled into the binary: the page works with no
//! network (no CDN, no font or script from elsewhere).

/// The page.
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// Its script: requests, sliders and fields, tables.
pub const APP_JS: &str = include_str!("../assets/app.js");
/// The plots: the report's figure data drawn as SVG, legends, layout.
pub const PLOT_JS: &str = include_str!("../assets/plot.js");
/// Its style sheet.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");
