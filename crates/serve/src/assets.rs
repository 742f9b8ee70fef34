//! The page's files, compiled into the binary: the page works with no
//! network (no CDN, no font or script from elsewhere).

/// The page.
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// Its script: requests, sliders, the plots drawn as SVG from the figures' data.
pub const APP_JS: &str = include_str!("../assets/app.js");
/// Its style sheet.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");
