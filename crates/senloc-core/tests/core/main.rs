//! senloc-core's reference suites, one test binary: the 1975 SPL, the modern locator and
//! the emitter fixes against closed forms, the report's equations and invariances.

mod classic_reference;
mod fix_reference;
mod ml_reference;
