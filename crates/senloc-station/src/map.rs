//! The map page at `/`: one HTML file with its own script (no library, no CDN, so it works
//! offline), drawing the sensors with their ids, 95% ellipses and status colours, the
//! tracks, the latest reports as rays, and a table of sensors with their warnings; it
//! follows `/v1/events` to stay live. An optional tile URL adds a base map.

/// The page.
pub const PAGE: &str = include_str!("../assets/map.html");
