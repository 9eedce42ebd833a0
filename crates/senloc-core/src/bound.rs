//! The Cramér–Rao lower bound of a sensor's position and bias, and of the unknowns beyond
//! the 1975 model: a clock offset, the field's wind, and the common-mode GPS error of the
//! target's track carried as a nuisance.

use crate::error::CoreError;
use crate::ml::{Medium, NoiseModel, add_offset_share, inv_sym, predict, predict_in_medium};
use crate::report::SensorData;

/// The bound at the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Bound on the position covariance (m^2).
    pub cov_xy: [[f64; 2]; 2],
    /// `sqrt(trace)`: the least RMSE of any unbiased position estimate (m).
    pub rmse: f64,
    /// Bound on the bias standard deviation (radians); `None` with the bias known.
    pub sd_bias: Option<f64>,
    /// Bound on the clock offset's standard deviation (s), where it is unknown.
    pub sd_clock: Option<f64>,
}

/// The CRLB for a sensor at (`x`, `y`) hearing the reports' targets at the reports'
/// reception times with bearing noise `sigma` (radians; a report's own sigma overrides),
/// and the bias known or not.
///
/// Fisher information `F = sum h_i h_i^T / sigma_i^2` with `h_i` the gradient of the model
/// bearing (delay included) with respect to (x, y, bias). With the bias unknown the
/// position bound is the inverse of the Schur complement, i.e. the position block of
/// `F^-1`; with it known, `A^-1` of the position block `A`.
///
/// # Examples
///
/// ```
/// use senloc_core::angle::bearing;
/// use senloc_core::propagation::emission_time;
/// use senloc_core::{Leg, Observation, SensorData, TargetPass, Track, Trajectory};
///
/// // A target flying east at 50 m/s, 200 m up; a sensor 500 m north of its track,
/// // rotated 3 degrees; sound at 340.5 m/s.
/// let c = 340.5;
/// let track = Track::Leg(Leg { course: 90f64.to_radians(), speed: 50.0,
///     x_ref: 0.0, y_ref: 0.0, t_ref: 0.0, z: 200.0 });
/// let (sx, sy, bias) = (2500.0, 500.0, 3f64.to_radians());
/// let reports: Vec<Observation> = (0..100)
///     .map(|k| {
///         let t = k as f64;
///         let tau = emission_time(&track, [sx, sy, 0.0], t, c).unwrap();
///         let p = track.position(tau);
///         Observation::new(t, bearing(sx, sy, p[0], p[1]) + bias)
///     })
///     .collect();
/// let data = SensorData {
///     sensor: "DR500",
///     passes: vec![TargetPass { target: "T1", track: &track, reports: reports.into() }],
/// };
/// use senloc_core::bound::crlb;
/// let unknown = crlb(&data, sx, sy, 1f64.to_radians(), c, false).unwrap();
/// let known = crlb(&data, sx, sy, 1f64.to_radians(), c, true).unwrap();
/// // Knowing the bias never hurts; the bound scales with the noise.
/// assert!(known.rmse <= unknown.rmse);
/// let half = crlb(&data, sx, sy, 0.5f64.to_radians(), c, false).unwrap();
/// assert!((half.rmse - unknown.rmse / 2.0).abs() < 1e-9 * unknown.rmse);
/// ```
pub fn crlb(
    data: &SensorData<'_>,
    x: f64,
    y: f64,
    sigma: f64,
    sound_speed: f64,
    bias_known: bool,
) -> Result<Bound, CoreError> {
    let mut f = [[0.0; 3]; 3];
    for pass in &data.passes {
        for o in pass.reports.iter() {
            let p = predict(pass.track, x, y, o.time, sound_speed)?;
            let s = o.sigma().unwrap_or(sigma) / o.weight.sqrt();
            let h = [p.d_dx, p.d_dy, 1.0];
            for a in 0..3 {
                for b in 0..3 {
                    f[a][b] += h[a] * h[b] / (s * s);
                }
            }
        }
    }
    let np = if bias_known { 2 } else { 3 };
    let inv = inv_sym(&f, np).ok_or(CoreError::Degenerate(crate::Degeneracy::ParallelLines {
        cond: 0.0,
    }))?;
    let cov_xy = [[inv[0][0], inv[0][1]], [inv[1][0], inv[1][1]]];
    Ok(Bound {
        cov_xy,
        rmse: (inv[0][0] + inv[1][1]).sqrt(),
        sd_bias: (!bias_known).then(|| inv[2][2].sqrt()),
        sd_clock: None,
    })
}

/// What the bound of [`crlb_with`] assumes beyond the reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundModel {
    /// The sound speed, the wind and the sensor's height the truth is in.
    pub medium: Medium,
    pub bias_known: bool,
    /// The sensor's clock offset is an unknown (at `clock_offset`, s: the reports' clock
    /// minus the track's).
    pub clock_unknown: bool,
    pub clock_offset: f64,
    /// How each report's noise scales with the geometry.
    pub noise: NoiseModel,
    /// The track's GPS error (m per axis, common to a pass): not an unknown but a nuisance
    /// the answer carries one for one, added to the bound as the fit's covariance adds it.
    pub track_sigma: Option<f64>,
}

impl BoundModel {
    /// The 1975 model: still air at `c`, the sensor on the ground, no clock offset.
    pub fn still(c: f64, bias_known: bool) -> Self {
        BoundModel {
            medium: Medium::still(c),
            bias_known,
            clock_unknown: false,
            clock_offset: 0.0,
            noise: NoiseModel::Constant,
            track_sigma: None,
        }
    }
}

/// The Fisher information of one sensor at its truth: its own unknowns (x, y, then the
/// bias and the clock offset where unknown; `np` of them), their cross terms with the
/// field's wind, and the wind's own.
#[derive(Debug, Clone, PartialEq)]
pub struct Information {
    pub own: [[f64; 4]; 4],
    pub cross: [[f64; 2]; 4],
    pub wind: [[f64; 2]; 2],
    pub np: usize,
    /// Slots of the bias and the clock offset in `own`, where unknown.
    pub bias_slot: Option<usize>,
    pub clock_slot: Option<usize>,
    /// Per pass with a track error: the pass's `sum_i h_i h_i,xy^T / s_i^2` (np x 2), how
    /// a common shift of its track moves the information, with its sigma (m).
    track: Vec<([[f64; 2]; 4], f64)>,
}

/// The Fisher information of a sensor at (`x`, `y`) with bearing noise `sigma` (radians; a
/// report's own sigma overrides, its weight divides the variance). The bias does not enter:
/// it shifts every bearing alike.
pub fn information(
    data: &SensorData<'_>,
    x: f64,
    y: f64,
    sigma: f64,
    m: &BoundModel,
) -> Result<Information, CoreError> {
    let bias_slot = (!m.bias_known).then_some(2);
    let clock_slot = m
        .clock_unknown
        .then_some(2 + usize::from(bias_slot.is_some()));
    let np = 2 + usize::from(bias_slot.is_some()) + usize::from(clock_slot.is_some());
    let mut info = Information {
        own: [[0.0; 4]; 4],
        cross: [[0.0; 2]; 4],
        wind: [[0.0; 2]; 2],
        np,
        bias_slot,
        clock_slot,
        track: Vec::new(),
    };
    for pass in &data.passes {
        let mut pass_m = [[0.0; 2]; 4];
        for o in pass.reports.iter() {
            let p = predict_in_medium(pass.track, x, y, o.time - m.clock_offset, &m.medium)?;
            let d = p.rho.hypot(p.dz);
            let k = match m.noise {
                NoiseModel::Constant => 1.0,
                NoiseModel::SqrtRange => (d + 1.0).sqrt(),
                NoiseModel::Elevation => {
                    1.0 / (p.rho / d.max(f64::MIN_POSITIVE)).max(10f64.to_radians().sin())
                }
            };
            let s = o.sigma().unwrap_or(sigma) * k / o.weight.sqrt();
            let w = 1.0 / (s * s);
            let mut h = [p.d_dx, p.d_dy, 0.0, 0.0];
            if let Some(b) = bias_slot {
                h[b] = 1.0;
            }
            if let Some(c) = clock_slot {
                h[c] = -p.d_dt;
            }
            let hw = p.d_dw;
            for a in 0..np {
                for b in 0..np {
                    info.own[a][b] += w * h[a] * h[b];
                }
                for c in 0..2 {
                    info.cross[a][c] += w * h[a] * hw[c];
                    pass_m[a][c] += w * h[a] * h[c];
                }
            }
            for c in 0..2 {
                for e in 0..2 {
                    info.wind[c][e] += w * hw[c] * hw[e];
                }
            }
        }
        if let Some(st) = pass.track.position_sigma().or(m.track_sigma) {
            if st > 0.0 {
                info.track.push((pass_m, st));
            }
        }
    }
    Ok(info)
}

impl Information {
    /// The covariance bound of the sensor's own unknowns (np x np), the track error
    /// added: `F^-1 + sum_k sigma_k^2 F^-1 M_k M_k^T F^-1` over the passes.
    pub fn covariance(&self) -> Result<[[f64; 4]; 4], CoreError> {
        let np = self.np;
        let inv = inv_sym(&self.own, np).ok_or(CoreError::Degenerate(
            crate::Degeneracy::SingularInformation,
        ))?;
        let mut cov = inv;
        for (m, st) in &self.track {
            add_offset_share(&mut cov, &inv, m, *st, np);
        }
        Ok(cov)
    }

    /// The bound of a covariance of the sensor's unknowns.
    fn bound_of(&self, cov: &[[f64; 4]; 4]) -> Bound {
        Bound {
            cov_xy: [[cov[0][0], cov[0][1]], [cov[1][0], cov[1][1]]],
            rmse: (cov[0][0] + cov[1][1]).sqrt(),
            sd_bias: self.bias_slot.map(|b| cov[b][b].sqrt()),
            sd_clock: self.clock_slot.map(|c| cov[c][c].sqrt()),
        }
    }

    /// The information on the wind with this sensor's own unknowns eliminated (the Schur
    /// complement `W - C^T F^-1 C`), and how its unknowns move per m/s of wind
    /// (`-F^-1 C`, np x 2).
    pub fn wind_share(&self) -> Result<WindInformation, CoreError> {
        let (schur, moves) = crate::ml::eliminate(&self.own, &self.cross, &self.wind, self.np)
            .ok_or(CoreError::Degenerate(
                crate::Degeneracy::SingularInformation,
            ))?;
        Ok(WindInformation { schur, moves })
    }
}

/// One sensor's information on the field's wind, its own unknowns eliminated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindInformation {
    /// `W - C^T F^-1 C` ((m/s)^-2).
    pub schur: [[f64; 2]; 2],
    /// How the sensor's unknowns move per m/s of wind, `-F^-1 C` (np x 2).
    pub moves: [[f64; 2]; 4],
}

/// The bound of one sensor in a model with a clock offset, a wind (known), the sensor's
/// height, a noise model and the track's GPS error.
pub fn crlb_with(
    data: &SensorData<'_>,
    x: f64,
    y: f64,
    sigma: f64,
    m: &BoundModel,
) -> Result<Bound, CoreError> {
    let info = information(data, x, y, sigma, m)?;
    Ok(info.bound_of(&info.covariance()?))
}

/// The bound of a field whose wind is an unknown shared by its sensors: the wind's
/// covariance (m/s squared), the inverse of the sum of the sensors' Schur complements, and
/// each sensor's bound with the wind's uncertainty added (`M C_w M^T`). A sensor whose own
/// information is singular is left `None` and gives no share.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldBound {
    pub wind_cov: [[f64; 2]; 2],
    pub sensors: Vec<Option<Bound>>,
}

/// [`FieldBound`] of the sensors' information; `None` when they do not fix the wind.
pub fn field_bound(sensors: &[Information]) -> Option<FieldBound> {
    let shares: Vec<_> = sensors.iter().map(|s| s.wind_share().ok()).collect();
    let mut h = [[0.0; 2]; 2];
    for sh in shares.iter().flatten() {
        let sc = &sh.schur;
        for c in 0..2 {
            for e in 0..2 {
                h[c][e] += sc[c][e];
            }
        }
    }
    let cw = inv_sym(&h, 2)?;
    let out = sensors
        .iter()
        .zip(&shares)
        .map(|(s, share)| {
            let mv = &share.as_ref()?.moves;
            let mut cov = s.covariance().ok()?;
            crate::ml::add_spread(&mut cov, mv, &cw, s.np);
            Some(s.bound_of(&cov))
        })
        .collect();
    Some(FieldBound {
        wind_cov: cw,
        sensors: out,
    })
}
