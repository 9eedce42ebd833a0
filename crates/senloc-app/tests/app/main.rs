//! senloc-app's tests, one binary, through the public API the front ends call: the
//! pipeline (a simulated field located within its ellipses, the answers moving with the
//! field, a field on the earth at its latitude and longitude, a bad sensor counted with
//! its reason and not stopping the others, linear paths at scale), the settings (flags and
//! the station's config build the same), the plan (the core's bound at a point, falling as
//! passes are added) and the fixes (exact bearings from known stations land on the
//! source).

mod fix;
mod pipeline;
mod plan;
mod settings;
mod util;
