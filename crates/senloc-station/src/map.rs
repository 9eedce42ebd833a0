//! The map page at `/` and the files it loads, all served from the binary (no CDN, so it
//! works offline): the page (`assets/map.html`, its own script on Leaflet), Leaflet
//! itself (vendored at a pinned version under `assets/vendor/`, with its licence) and the
//! favicon. The page and these files hold no data, so they are served without the token:
//! the page asks for it in a form and sends it with every request it makes.

/// The page.
pub const PAGE: &str = include_str!("../assets/map.html");

/// The vendored Leaflet's version (its files are under `assets/vendor/leaflet-<version>/`).
pub const LEAFLET_VERSION: &str = "1.9.4";

/// The favicon (SVG).
pub const FAVICON: &str = include_str!("../assets/favicon.svg");

/// The files under `/assets/`: name, media type, bytes.
const ASSETS: &[(&str, &str, &str)] = &[
    (
        "leaflet.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/leaflet-1.9.4/leaflet.js"),
    ),
    (
        "leaflet.css",
        "text/css; charset=utf-8",
        include_str!("../assets/vendor/leaflet-1.9.4/leaflet.css"),
    ),
    (
        "leaflet-LICENSE.txt",
        "text/plain; charset=utf-8",
        include_str!("../assets/vendor/leaflet-1.9.4/LICENSE"),
    ),
    ("favicon.svg", "image/svg+xml", FAVICON),
];

/// The file `/assets/{name}`: its media type and bytes, or `None`.
pub fn asset(name: &str) -> Option<(&'static str, &'static str)> {
    ASSETS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, t, b)| (*t, *b))
}

/// The names of the files under `/assets/`.
pub fn asset_names() -> impl Iterator<Item = &'static str> {
    ASSETS.iter().map(|(n, _, _)| *n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vendored_files_are_the_pinned_leaflet_with_its_licence() {
        let (_, js) = asset("leaflet.js").unwrap();
        assert!(js.contains(&format!("\"{LEAFLET_VERSION}\"")));
        let (_, l) = asset("leaflet-LICENSE.txt").unwrap();
        assert!(l.starts_with("BSD 2-Clause License"));
        assert!(asset("../map.rs").is_none());
        // The page loads what is served, and nothing from another host.
        for n in ["leaflet.js", "leaflet.css"] {
            assert!(PAGE.contains(&format!("/assets/{n}")), "{n}");
        }
        assert!(!PAGE.contains("//unpkg") && !PAGE.contains("cdn"));
    }
}
