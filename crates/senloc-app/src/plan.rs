//! Survey planning for every front end: the grid of an area, the predictions of
//! [`senloc_sim::survey`] at its points, and their summary. The files are senloc-io's
//! ([`senloc_io::plan`]: the areas, the GPX routes, the outputs); route TOML and waypoint
//! CSV are senloc-sim's; this module only chooses the reader of a route.
//!
//! Bounds: a grid of at most [`senloc_sim::survey::MAX_POINTS`] points, found before any
//! is made; polygons filled by scanlines whose crossings (an edge a grid row, never points
//! times edges) are counted from the edges and bounded by [`MAX_SCAN_CROSSINGS`] before a
//! row is scanned; the work of the plan (points times looks) bounded by
//! [`senloc_sim::survey::check_work`].

use std::path::Path;

use senloc_io::geo::LocalFrame;
use senloc_io::plan::{
    GpxRoute, OutcomeSummary, PassSummary, PlanCell, PlanCells, RulesSummary, SuggestionSummary,
};
use senloc_io::track::TrackFormat;
use senloc_sim::route::{OpenLegs, Route};
use senloc_sim::survey::{
    self, MAX_POINTS, PlanRules, Prediction, SampledRoute, Suggestion, Worst, share_under,
};

// The area's model is its format's (senloc-io reads it, and cannot name this crate).
pub use senloc_io::plan::{Area, PlanError};

// The sensors an area lists are the points a plan evaluates: one number.
const _: () = assert!(senloc_io::plan::MAX_AREA_SENSORS == MAX_POINTS);

/// What a route file needs besides its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteContext<'a> {
    /// The local frame, for a GPX route.
    pub frame: Option<&'a LocalFrame>,
    /// The sensors' ground altitude (m) a GPX route's elevations are measured from.
    pub ground_alt: f64,
    /// Bounds legs given without a duration.
    pub open: Option<&'a OpenLegs>,
    /// The speed (m/s) of a GPX route whose points have no times.
    pub speed: Option<f64>,
}

/// Parses a route file: a GPX (read by [`senloc_io::plan::parse_gpx_route`]: its tracks of
/// timed points, or without times its routes and tracks flown at `ctx.speed`; on the
/// earth, so a frame is needed), a CSV of waypoints (read by
/// [`senloc_io::plan::parse_route_csv`]), or route TOML ([`senloc_sim::route`]'s, by the
/// `toml` crate, as its scenarios are).
pub fn parse_route(text: &str, path: &Path, ctx: &RouteContext<'_>) -> Result<Route, PlanError> {
    let in_file = |e: senloc_sim::route::RouteError| PlanError::new(Some(path), e.line, e.message);
    if senloc_io::track::detect_format(text) == TrackFormat::Gpx {
        let Some(frame) = ctx.frame else {
            return Err(PlanError::new(
                Some(path),
                None,
                "a GPX route is on the earth; give the WGS84 origin of the local frame",
            )
            .with_hint(senloc_io::error::InputHint::Origin));
        };
        let gpx = GpxRoute {
            frame,
            ground_alt: ctx.ground_alt,
            speed: ctx.speed,
            max_points: senloc_sim::route::MAX_WAYPOINTS,
        };
        let passes = senloc_io::plan::parse_gpx_route(text, path, &gpx)?;
        return Route::from_samples(passes).map_err(in_file);
    }
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        let waypoints =
            senloc_io::plan::parse_route_csv(text, path, senloc_sim::route::MAX_WAYPOINTS)?;
        Route::from_waypoints(waypoints).map_err(in_file)
    } else {
        Route::from_toml_str(text, ctx.open).map_err(in_file)
    }
}

/// Reads a route file (see [`parse_route`]).
pub fn read_route(path: &Path, ctx: &RouteContext<'_>) -> Result<Route, PlanError> {
    let text = senloc_io::read_text(path).map_err(|e| PlanError::located(&e))?;
    parse_route(&text, path, ctx)
}

#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub points: Vec<[f64; 2]>,
    /// The sensors' ids, for an area of sensors; `None` for a grid.
    pub ids: Option<Vec<String>>,
    /// The grid spacing (m), for a grid.
    pub spacing: Option<f64>,
}

/// The most row crossings a polygon's scan may take (an edge crosses every grid row its
/// height spans): about a second of work, and a bound known from the edges alone before
/// any row is scanned.
pub const MAX_SCAN_CROSSINGS: u64 = 50_000_000;

/// The grid of an area: cell centres `spacing` apart over its box (each inside the box, or
/// inside its polygons), or its sensors. Refused past [`MAX_POINTS`] points or
/// [`MAX_SCAN_CROSSINGS`] crossings before any point is made.
pub fn grid(area: &Area, spacing: f64) -> Result<Grid, String> {
    if let Area::Points(p) = area {
        return Ok(Grid {
            points: p.iter().map(|(_, q)| *q).collect(),
            ids: Some(p.iter().map(|(id, _)| id.clone()).collect()),
            spacing: None,
        });
    }
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(format!("grid spacing {spacing} m: it must be positive"));
    }
    let b = area.bounds().ok_or("the area is empty")?;
    // Cell centres at x0 + i g up to the box's edge: no centre outside it.
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    let nx = (w / spacing + 0.5).floor();
    let ny = (h / spacing + 0.5).floor();
    let none_inside = || {
        format!(
            "no {spacing} m grid point falls inside the area ({} x {} m): make the spacing \
             finer",
            senloc_core::fmt::rounded(w, 3),
            senloc_core::fmt::rounded(h, 3)
        )
    };
    if nx.is_nan() || ny.is_nan() || nx * ny > MAX_POINTS as f64 {
        return Err(format!(
            "a {spacing} m grid over {:.0} x {:.0} m is {:.0} points, over {MAX_POINTS}; make \
             the spacing coarser",
            w,
            h,
            nx * ny
        ));
    }
    if nx < 1.0 || ny < 1.0 {
        return Err(none_inside());
    }
    let (nx, ny) = (nx as usize, ny as usize);
    let x0 = b[0] + 0.5 * spacing;
    let y0 = b[1] + 0.5 * spacing;
    let mut points = Vec::new();
    match area {
        Area::Box(_) => {
            points.reserve(nx * ny);
            for j in 0..ny {
                for i in 0..nx {
                    points.push([x0 + i as f64 * spacing, y0 + j as f64 * spacing]);
                }
            }
        }
        Area::Polygons(polys) => scan(polys, x0, y0, spacing, nx, ny, &mut points)?,
        Area::Points(_) => unreachable!(),
    }
    if points.is_empty() {
        return Err(none_inside());
    }
    Ok(Grid {
        points,
        ids: None,
        spacing: Some(spacing),
    })
}

/// The rows `j` (centre `y0 + j g`, `j < ny`) an edge from `ya` to `yb` crosses, half-open
/// in y as the crossing test is: `y` in `[min, max)`.
fn rows_of(ya: f64, yb: f64, y0: f64, g: f64, ny: usize) -> std::ops::Range<usize> {
    let (lo, hi) = (ya.min(yb), ya.max(yb));
    let first = ((lo - y0) / g).ceil().max(0.0);
    let end = ((hi - y0) / g).ceil().clamp(0.0, ny as f64);
    let first = first.min(end);
    first as usize..end as usize
}

/// The cell centres inside the polygons (even-odd), row by row: the edges sorted once by
/// their first row, an active list of those spanning the row, so that a row costs its
/// crossings; the crossings of all rows are counted from the edges first and bounded.
fn scan(
    polys: &[Vec<Vec<[f64; 2]>>],
    x0: f64,
    y0: f64,
    g: f64,
    nx: usize,
    ny: usize,
    points: &mut Vec<[f64; 2]>,
) -> Result<(), String> {
    // Each edge that crosses a row: its rows and its line, x = x_a + (y - y_a) s.
    struct Edge {
        first: u32,
        end: u32,
        xa: f64,
        ya: f64,
        slope: f64,
    }
    let n: usize = polys.iter().flatten().map(Vec::len).sum();
    let mut edges: Vec<Edge> = Vec::with_capacity(n);
    for r in polys.iter().flatten() {
        for w in r.windows(2) {
            let (a, c) = (w[0], w[1]);
            let rows = rows_of(a[1], c[1], y0, g, ny);
            if a[1] != c[1] && !rows.is_empty() {
                edges.push(Edge {
                    // Rows fit u32: there are at most MAX_POINTS of them.
                    first: rows.start as u32,
                    end: rows.end as u32,
                    xa: a[0],
                    ya: a[1],
                    slope: (c[0] - a[0]) / (c[1] - a[1]),
                });
            }
        }
    }
    let crossings: u64 = edges.iter().map(|e| u64::from(e.end - e.first)).sum();
    if crossings > MAX_SCAN_CROSSINGS {
        return Err(format!(
            "the polygons' edges cross the {g} m grid's rows {crossings} times, more than the \
             {MAX_SCAN_CROSSINGS} senloc scans: make the spacing coarser or simplify the \
             polygons"
        ));
    }
    // The edge table by first row, a counting sort: linear in the edges and the rows.
    let mut starts = vec![0u32; ny + 1];
    for e in &edges {
        starts[e.first as usize + 1] += 1;
    }
    for j in 0..ny {
        starts[j + 1] += starts[j];
    }
    let mut order = vec![0u32; edges.len()];
    let mut fill = starts.clone();
    for (k, e) in edges.iter().enumerate() {
        let f = &mut fill[e.first as usize];
        order[*f as usize] = k as u32;
        *f += 1;
    }
    drop(fill);
    // The points may be as many as the box's cells; only those made are touched.
    points.reserve(nx * ny);
    let mut next = 0usize;
    let mut active: Vec<&Edge> = Vec::new();
    let mut xs = Vec::new();
    for j in 0..ny {
        let y = y0 + j as f64 * g;
        while next < order.len() && (next as u32) < starts[j + 1] {
            active.push(&edges[order[next] as usize]);
            next += 1;
        }
        active.retain(|e| e.end as usize > j);
        xs.clear();
        xs.extend(active.iter().map(|e| e.xa + (y - e.ya) * e.slope));
        xs.sort_unstable_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Cell centres between the crossings: even-odd inside.
            let i0 = ((pair[0] - x0) / g).ceil().max(0.0);
            let i1 = ((pair[1] - x0) / g).floor().min(nx as f64 - 1.0);
            if i1 < i0 {
                continue;
            }
            for i in i0 as usize..=i1 as usize {
                points.push([x0 + i as f64 * g, y]);
            }
        }
    }
    Ok(())
}

/// A plan: the predictions at every point of a grid, and their summary.
#[derive(Debug, Clone)]
pub struct PlanOutcome {
    pub grid: Grid,
    pub predictions: Vec<Prediction>,
    pub target_error: f64,
    /// The share of the points whose 95% radius is at most `target_error`.
    pub share_under: f64,
    pub worst: Worst,
    /// The median 95% radius (m); infinite when more than half are unlocatable.
    pub median_r95: f64,
}

/// The plan of a route over a grid; its work (points times looks) bounded before it
/// starts ([`survey::check_work`]).
/// Why a plan was not made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlanRefusal {
    /// The bound on work: the grid, the area and the rules ask for too much of it.
    #[error("{0}")]
    Work(String),
    /// The route cannot be sampled by the rules.
    #[error("{0}")]
    Route(String),
    /// The front end said to stop (its `go_on` said no): an interrupt, not a result.
    #[error("stopped")]
    Stopped,
}

/// The plan of a route over the grid; `go_on` is asked between blocks of the grid's
/// points (on the calling thread: a front end's interrupt), [`PlanRefusal::Stopped`] once
/// it says no.
pub fn plan(
    route: &Route,
    rules: &PlanRules,
    grid: Grid,
    target_error: f64,
    go_on: &dyn Fn() -> bool,
) -> Result<PlanOutcome, PlanRefusal> {
    survey::check_work(route.passes.iter(), rules, grid.points.len()).map_err(PlanRefusal::Work)?;
    let sampled = SampledRoute::new(route, rules).map_err(PlanRefusal::Route)?;
    let predictions =
        survey::predict_until(&sampled, &grid.points, go_on).ok_or(PlanRefusal::Stopped)?;
    Ok(outcome(predictions, grid, target_error))
}

fn outcome(predictions: Vec<Prediction>, grid: Grid, target_error: f64) -> PlanOutcome {
    let mut sorted: Vec<f64> = predictions.iter().map(|p| p.r95).collect();
    let share = share_under(&sorted, target_error);
    let worst = Worst::of(sorted.iter().copied());
    sorted.sort_unstable_by(f64::total_cmp);
    PlanOutcome {
        share_under: share,
        worst,
        median_r95: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        grid,
        predictions,
        target_error,
    }
}

/// The plan of a route with a suggested second leg added, on the same grid; `go_on` as
/// for [`plan`].
pub fn plan_with(
    route: &Route,
    s: &Suggestion,
    rules: &PlanRules,
    grid: Grid,
    target_error: f64,
    go_on: &dyn Fn() -> bool,
) -> Result<PlanOutcome, PlanRefusal> {
    let passes = || route.passes.iter().chain(std::iter::once(&s.pass));
    survey::check_work(passes(), rules, grid.points.len()).map_err(PlanRefusal::Work)?;
    let sampled = SampledRoute::of_passes(passes(), rules).map_err(PlanRefusal::Route)?;
    let predictions =
        survey::predict_until(&sampled, &grid.points, go_on).ok_or(PlanRefusal::Stopped)?;
    Ok(outcome(predictions, grid, target_error))
}

/// The plan's points and predictions as senloc-io's writers take them, handed to `f`.
pub fn with_cells<R>(o: &PlanOutcome, f: impl FnOnce(&PlanCells<'_>) -> R) -> R {
    let cell = |k: usize| {
        o.predictions.get(k).map_or(
            PlanCell {
                r95: f64::INFINITY,
                rmse: f64::INFINITY,
                reports: 0,
            },
            |p| PlanCell {
                r95: p.r95,
                rmse: p.rmse,
                reports: p.reports,
            },
        )
    };
    f(&PlanCells {
        points: &o.grid.points,
        ids: o.grid.ids.as_deref(),
        spacing: o.grid.spacing,
        target_error: o.target_error,
        cell: &cell,
    })
}

/// A plan's summary in the numbers senloc-io's summary writer takes.
pub fn outcome_summary(o: &PlanOutcome) -> OutcomeSummary {
    OutcomeSummary {
        points: o.grid.points.len(),
        spacing: o.grid.spacing,
        target_error: o.target_error,
        share_under: o.share_under,
        median_r95: o.median_r95,
        located: o.worst.located,
        unlocatable: o.worst.unlocatable,
        max_r95: o.worst.max_r95,
    }
}

/// The JSON summary of a run (see [`senloc_io::plan::summary_json`]): the plan, the rules,
/// and with a suggestion its leg and the plan after it.
pub fn summary_json(
    before: &PlanOutcome,
    rules: &PlanRules,
    route: &Route,
    suggested: Option<(&Suggestion, &PlanOutcome)>,
) -> String {
    let noise = match rules.noise {
        survey::PlanNoise::Constant(s) => ("constant", "sigma_deg", s.to_degrees()),
        survey::PlanNoise::SqrtRange(s) => ("sqrt_range", "sigma0_deg", s.to_degrees()),
        survey::PlanNoise::Elevation(s) => ("elevation", "sigma_deg", s.to_degrees()),
    };
    let rules = RulesSummary {
        range_m: rules.range,
        look_interval_s: rules.delta,
        report_interval_s: rules.interval,
        max_reports: rules.max_reports,
        sound_speed_mps: rules.sound_speed,
        bin_width_deg: rules.bin_width.to_degrees(),
        bias_known: rules.bias_known,
        track_sigma_m: rules.track_sigma,
        sensor_height_m: rules.sensor_height,
        noise,
    };
    let passes: Vec<PassSummary<'_>> = route
        .passes
        .iter()
        .map(|p| PassSummary {
            id: &p.id,
            waypoints: p.track.samples().len(),
            duration_s: p.track.samples().last().map_or(0.0, |s| s.t),
        })
        .collect();
    let suggestion = suggested.and_then(|(s, after)| {
        // A suggested leg is a straight pass: its two ends.
        let [a, b] = [
            s.pass.track.samples().first()?,
            s.pass.track.samples().get(1)?,
        ];
        Some(SuggestionSummary {
            direction_deg: s.direction_deg,
            offset_m: s.offset_m,
            height_m: s.height_m,
            speed_mps: s.speed,
            start: [a.x, a.y],
            end: [b.x, b.y],
            duration_s: b.t,
            candidates: s.tried,
            plan: outcome_summary(after),
        })
    });
    senloc_io::plan::summary_json(
        &outcome_summary(before),
        &rules,
        &passes,
        suggestion.as_ref(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use senloc_io::plan::{parse_area, parse_points_csv, plan_csv};

    #[test]
    fn a_polygon_grid_holds_the_cells_inside_it() {
        // A 1000 m square with a 400 m square hole: 100 - 16 cells of 100 m.
        let outer = vec![
            [0.0, 0.0],
            [1000.0, 0.0],
            [1000.0, 1000.0],
            [0.0, 1000.0],
            [0.0, 0.0],
        ];
        let hole = vec![
            [300.0, 300.0],
            [700.0, 300.0],
            [700.0, 700.0],
            [300.0, 700.0],
            [300.0, 300.0],
        ];
        let g = grid(&Area::Polygons(vec![vec![outer, hole]]), 100.0).unwrap();
        assert_eq!(g.points.len(), 84);
        assert!(!g.points.contains(&[450.0, 450.0]));
        let b = grid(&Area::Box([0.0, 0.0, 1000.0, 1000.0]), 100.0).unwrap();
        assert_eq!(b.points.len(), 100);
    }

    fn square(x0: f64, y0: f64, s: f64) -> String {
        format!(
            "[[{x0},{y0}],[{},{y0}],[{},{}],[{x0},{}],[{x0},{y0}]]",
            x0 + s,
            x0 + s,
            y0 + s,
            y0 + s
        )
    }

    #[test]
    fn a_geojson_hole_read_through_the_crate_leaves_its_cells_out() {
        // A 1000 m square with a hole of 80 m around one cell centre (450, 450): 100 cells
        // less 1, the hole's given in a Feature of a FeatureCollection.
        let text = format!(
            r#"{{"type":"FeatureCollection","features":[{{"type":"Feature","properties":{{"name":"field"}},
              "geometry":{{"type":"Polygon","coordinates":[{},{}]}}}}]}}"#,
            square(0.0, 0.0, 1000.0),
            square(410.0, 410.0, 80.0)
        );
        let a = parse_area(&text, Path::new("a.geojson"), None).unwrap();
        let g = grid(&a, 100.0).unwrap();
        assert_eq!(g.points.len(), 99);
        assert!(!g.points.contains(&[450.0, 450.0]));
        assert!(g.points.contains(&[350.0, 450.0]));
    }

    #[test]
    fn no_cell_centre_lies_outside_a_box() {
        let e = grid(&Area::Box([0.0, 0.0, 10.0, 10.0]), 1e9).unwrap_err();
        assert!(e.contains("no 1000000000 m grid point falls inside"), "{e}");
        // 120 m across at 100 m: one centre (50 m in), not a second at 150 m.
        for (b, g) in [
            ([0.0, 0.0, 120.0, 120.0], 100.0),
            ([-3.0, 2.0, 97.5, 41.0], 7.0),
        ] {
            let pts = grid(&Area::Box(b), g).unwrap().points;
            assert!(!pts.is_empty());
            for p in &pts {
                assert!(
                    p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3],
                    "{p:?}"
                );
            }
            // Every centre of the cells that fit: floor(w / g + 1/2) a row.
            let per = |w: f64| (w / g + 0.5).floor() as usize;
            assert_eq!(pts.len(), per(b[2] - b[0]) * per(b[3] - b[1]));
        }
    }

    #[test]
    fn the_plans_own_csv_reads_back_as_an_area() {
        let ids = ["a,b", "say \"hi\"", "=SUM(A1)", "plain"];
        let pts: Vec<(String, [f64; 2])> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| (id.to_string(), [i as f64 * 100.0, 50.0]))
            .collect();
        let g = grid(&Area::Points(pts.clone()), 50.0).unwrap();
        let n = g.points.len();
        let o = outcome(
            vec![
                Prediction {
                    r95: 3.0,
                    rmse: 1.0,
                    cov: None,
                    reports: 4
                };
                n
            ],
            g,
            10.0,
        );
        let csv = with_cells(&o, |c| plan_csv(c, None));
        let back = parse_points_csv(&csv, Path::new("plan.csv"), None).unwrap();
        // The writer quotes a formula and the reader takes the quote off: ids come back as
        // they were.
        let want: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
        let got: Vec<String> = back.iter().map(|(id, _)| id.clone()).collect();
        assert_eq!(got, want);
        assert_eq!(back[3].1, [300.0, 50.0]);
    }

    fn untimed_route(points: usize) -> String {
        let mut s =
            String::from("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\">\n<rte><name>R</name>\n");
        for i in 0..points {
            s.push_str(&format!(
                "<rtept lat=\"{:.6}\" lon=\"7.68\"><ele>100</ele></rtept>\n",
                45.07 + i as f64 * 1e-5
            ));
        }
        s.push_str("</rte>\n</gpx>\n");
        s
    }

    #[test]
    fn a_route_is_read_by_its_format() {
        let f = LocalFrame::new(45.07, 7.68, 0.0).unwrap();
        let ctx = RouteContext {
            frame: Some(&f),
            ground_alt: 40.0,
            open: None,
            speed: Some(20.0),
        };
        // A GPX through senloc-io: heights above the ground altitude.
        let r = parse_route(&untimed_route(3), Path::new("r.gpx"), &ctx).unwrap();
        assert_eq!(r.passes[0].id, "R");
        assert_eq!(r.passes[0].track.samples()[0].z, 60.0);
        // Without the frame a GPX is refused; a CSV of waypoints is senloc-sim's.
        let no_frame = RouteContext { frame: None, ..ctx };
        let e = parse_route(&untimed_route(3), Path::new("r.gpx"), &no_frame).unwrap_err();
        assert!(e.message.contains("WGS84 origin"), "{e}");
        let r = parse_route("x,y,speed\n0,0,10\n100,0,10\n", Path::new("r.csv"), &ctx).unwrap();
        assert_eq!(r.passes.len(), 1);
        let e =
            parse_route("x,y,speed\n0,0,10\n100,0,ten\n", Path::new("r.csv"), &ctx).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
    }

    /// A comb of `n` horizontal teeth on a spine: rows grow with the vertices, but each row
    /// crosses a few edges, so a scan that looks at every edge a row is quadratic. The teeth
    /// hold whole cells: 2 rows of 2 (x 1.5, 2.5) a tooth, beside 4 of the spine's.
    fn comb(n: usize) -> Area {
        let mut ring = vec![[0.0, 0.0]];
        for j in 0..n {
            let y = 4.0 * j as f64;
            ring.extend([[1.0, y], [1.0, y + 1.0], [3.0, y + 1.0], [3.0, y + 3.0]]);
            ring.extend([[1.0, y + 3.0], [1.0, y + 4.0]]);
        }
        ring.extend([[0.0, 4.0 * n as f64], [0.0, 0.0]]);
        Area::Polygons(vec![vec![ring]])
    }

    #[test]
    fn a_polygon_is_scanned_in_linear_time() {
        let (small, large) = (comb(20_000), comb(200_000));
        assert_eq!(
            grid(&small, 1.0).unwrap().points.len(),
            20_000 * (2 * 2 + 4)
        );
        let scan = |a: &Area| {
            grid(a, 1.0).unwrap();
        };
        let ratio = senloc_testkit::growth(&|| scan(&small), &|| scan(&large));
        assert!(
            ratio < 20.0,
            "10 times the vertices took {ratio:.1} times as long"
        );
    }

    #[test]
    fn a_scan_past_its_crossings_is_refused_before_it_starts() {
        // A tall comb of 5,000 narrow teeth, 5,000 rows high: 5e7 crossings and more, none
        // of them a cell.
        let (n, h) = (5_000usize, 5_001.0);
        let mut ring = vec![[0.0, 0.0], [2.0 * n as f64, 0.0]];
        for i in (0..n).rev() {
            let x = 2.0 * i as f64;
            ring.extend([[x + 0.2, 0.1], [x + 0.2, h], [x + 0.1, h], [x + 0.1, 0.1]]);
        }
        ring.push([0.0, 0.0]);
        let t = std::time::Instant::now();
        let e = grid(&Area::Polygons(vec![vec![ring]]), 1.0).unwrap_err();
        assert!(e.contains("make the spacing coarser"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 2.0);
    }

    #[test]
    fn a_huge_grid_is_refused_before_it_is_made() {
        let e = grid(&Area::Box([0.0, 0.0, 1e7, 1e7]), 1.0).unwrap_err();
        assert!(e.contains("coarser"), "{e}");
    }
}

/// The route dispatch on arbitrary input (proptest, a fixed seed): an error or a value,
/// never a panic.
#[cfg(test)]
mod props {
    use super::*;
    use proptest::prelude::*;

    fn frame() -> LocalFrame {
        LocalFrame::new(45.07, 7.68, 0.0).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 200,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(18),
            ..ProptestConfig::default()
        })]

        #[test]
        fn the_area_grid_never_panics(text in ".{0,400}", geo in any::<bool>()) {
            let f = frame();
            let fr = geo.then_some(&f);
            for name in ["a.geojson", "a.csv"] {
                if let Ok(a) = senloc_io::plan::parse_area(&text, Path::new(name), fr) {
                    let _ = grid(&a, 50.0);
                }
            }
            if let Ok(a) = senloc_io::plan::parse_box(&text, fr) {
                let _ = grid(&a, 100.0);
            }
        }

        #[test]
        fn the_route_readers_never_panic(text in ".{0,400}", speed in any::<bool>()) {
            let f = frame();
            let open = OpenLegs { area: [0.0, 0.0, 1000.0, 1000.0], range: 3000.0 };
            let ctx = RouteContext {
                frame: Some(&f),
                ground_alt: 0.0,
                open: Some(&open),
                speed: speed.then_some(20.0),
            };
            for name in ["r.toml", "r.csv"] {
                let _ = parse_route(&text, Path::new(name), &ctx);
            }
            let gpx = format!("<gpx version=\"1.1\"><rte><rtept lat=\"45.07\" lon=\"7.68\">{text}</rtept></rte></gpx>");
            let _ = parse_route(&gpx, Path::new("r.gpx"), &ctx);
        }

    }
}
