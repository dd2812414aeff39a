//! The page's own files, the plotting library (uPlot 1.6.32 from the npm registry) and

//! its licence, all served from the binary (the page needs no network).
pub const INDEX_HTML: &str = include_str!("../page/index.html");
pub const MONITOR_JS: &str = include_str!("../page/monitor.js");
pub const MONITOR_CSS: &str = include_str!("../page/monitor.css");
pub const UPLOT_JS: &str = include_str!("../page/vendor/uplot-1.6.32/uPlot.iife.min.js");
pub const UPLOT_CSS: &str = include_str!("../page/vendor/uplot-1.6.32/uPlot.min.css");
pub const UPLOT_LICENSE: &str = include_str!("../page/vendor/uplot-1.6.32/LICENSE");
