//! Synthetic measurement sessions with known truth: periods generated from a known
//! tensor, CoM, mass and table model, with noise. Used by the round-trip and coverage
//! tests, `examples/coverage.rs`, and anyone checking the method.

use crate::inertia::tensor_from_elements;
use crate::mass_properties::MassProperties;
use crate::measure::pendulum::period_from_inertia;
use nalgebra::Vector3;
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The true state of a synthetic session and its noise model.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    /// Ixx, Iyy, Izz, Pxy, Pxz, Pyz about the CoM (kg·m², Pxy = ∫xy dm).
    pub tensor: [f64; 6],
    /// CoM in G (m).
    pub com_g_m: [f64; 3],
    /// Mass (kg).
    pub mass_kg: f64,
    /// Table stiffness (N·m/rad).
    pub k_nm_per_rad: f64,
    /// MOI of the empty table top (kg·m²).
    pub table_kg_m2: f64,
    /// Calibration body MOI (kg·m²) and the standard uncertainty of its certificate.
    pub calibration_kg_m2: (f64, f64),
    /// Setup MOI (table + fixture) of the vertical, horizontal and 45° fixtures (kg·m²).
    pub setups_kg_m2: [f64; 3],
    /// Orientation axes (unit, G) with the fixture index each uses.
    pub axes: Vec<([f64; 3], usize)>,
    /// A point of the shaft axis in G for every orientation (m).
    pub through_g_m: Vec<[f64; 3]>,
    /// Standard deviation of one period reading (s); also the session's timer_u_s.
    pub sigma_s: f64,
    /// Readings per set.
    pub repeats: usize,
    /// Standard uncertainties reported for mass (kg) and each CoM coordinate (m).
    pub mass_u_kg: f64,
    pub com_u_m: f64,
    /// `axis_u_deg` written on every fixture; the body is then mounted on each axis
    /// tilted by two independent normal angles of that standard deviation (°).
    pub axis_u_deg: Option<f64>,
    /// Axes the body is really mounted on, one per orientation (`None`: the stated
    /// `axes`): a mounting error the session does not know about.
    pub mounted_axes: Option<Vec<[f64; 3]>>,
}

impl Truth {
    /// A payload like the example: the thesis CAD tensor with deduced signs, CoM 1 mm
    /// off the shaft axes, thesis axes (x, y, z, and the 45° axes x+y, x+z, y+z).
    pub fn example_like() -> Self {
        let r = std::f64::consts::FRAC_1_SQRT_2;
        Self {
            tensor: [0.010601, 0.010601, 0.013255, 1.3e-5, -2.6e-5, 5.5e-5],
            com_g_m: [2.7e-4, -3.7e-4, 1.25e-3],
            mass_kg: 3.4,
            k_nm_per_rad: 0.31,
            table_kg_m2: 0.0042,
            calibration_kg_m2: (0.00612, 3e-6),
            setups_kg_m2: [0.0073, 0.0101, 0.0114],
            axes: vec![
                ([1.0, 0.0, 0.0], 1),
                ([0.0, 1.0, 0.0], 1),
                ([0.0, 0.0, 1.0], 0),
                ([r, r, 0.0], 1),
                ([r, 0.0, r], 2),
                ([0.0, r, r], 2),
            ],
            through_g_m: vec![[0.0; 3]; 6],
            sigma_s: 3e-4,
            repeats: 10,
            mass_u_kg: 5e-4,
            com_u_m: 5e-5,
            axis_u_deg: None,
            mounted_axes: None,
        }
    }

    /// MOI about the shaft axis of orientation `o` (body only, incl. m d²).
    pub fn about_shaft(&self, o: usize) -> f64 {
        self.about_axis(o, Vector3::from(self.axes[o].0))
    }

    /// MOI about the axis `axis` through orientation `o`'s shaft point (incl. m d²).
    pub fn about_axis(&self, o: usize, axis: Vector3<f64>) -> f64 {
        let j = tensor_from_elements(&self.tensor);
        let u = axis.normalize();
        let r = Vector3::from(self.com_g_m) - Vector3::from(self.through_g_m[o]);
        let d2 = r.norm_squared() - r.dot(&u).powi(2);
        (u.transpose() * j * u)[(0, 0)] + self.mass_kg * d2
    }

    /// Writes `session.toml` and `periods.csv` into `dir`, drawing the readings and the
    /// reported calibration, mass and CoM values from `rng`. Returns the TOML path.
    pub fn write<R: Rng>(&self, dir: &Path, rng: &mut R) -> std::io::Result<PathBuf> {
        self.write_with(dir, rng, &WriteOptions::default())
    }

    /// The true mass properties (tensor about the CoM, CoM in G, mass).
    pub fn mass_properties(&self) -> MassProperties {
        MassProperties {
            mass_kg: self.mass_kg,
            com_g_m: Vector3::from(self.com_g_m),
            tensor_kg_m2: tensor_from_elements(&self.tensor),
        }
    }

    /// The same payload on the same table with point masses `(m_i, r_i)` (kg, m in G)
    /// added by the exact update ([`MassProperties::with_masses`]).
    pub fn with_masses(&self, masses: &[(f64, Vector3<f64>)]) -> Truth {
        let p = self.mass_properties().with_masses(masses);
        Truth {
            tensor: p.elements(),
            com_g_m: p.com_g_m.into(),
            mass_kg: p.mass_kg,
            ..self.clone()
        }
    }

    /// [`Truth::write`] with file names and what the session shares with another one.
    pub fn write_with<R: Rng>(&self, dir: &Path, rng: &mut R, opts: &WriteOptions) -> std::io::Result<PathBuf> {
        self.write_designed(dir, rng, opts, None)
    }

    /// [`Truth::write_with`] with the number of readings of each orientation's body set
    /// (`None`: [`Truth::repeats`] for every set); the table sets keep `repeats`.
    pub fn write_designed<R: Rng>(
        &self,
        dir: &Path,
        rng: &mut R,
        opts: &WriteOptions,
        body_repeats: Option<&[usize]>,
    ) -> std::io::Result<PathBuf> {
        let mut n = || -> f64 { rng.sample(StandardNormal) };
        let k = self.k_nm_per_rad;
        let mut csv = String::from("set,repeat,period_s\n");
        let mut table_sets: Vec<(String, f64)> = vec![
            ("empty".into(), self.table_kg_m2),
            ("calibration".into(), self.table_kg_m2 + self.calibration_kg_m2.0),
        ];
        let fixture_names = ["vertical", "horizontal", "45deg"];
        for (f, name) in fixture_names.iter().enumerate() {
            table_sets.push((format!("tare-{name}"), self.setups_kg_m2[f]));
        }
        let mounted: Vec<Vector3<f64>> = (0..self.axes.len()).map(|o| self.mounted_axis(o, &mut n)).collect();
        let body_sets: Vec<(String, f64)> = (0..self.axes.len())
            .map(|o| {
                (
                    format!("O{o}"),
                    self.setups_kg_m2[self.axes[o].1] + self.about_axis(o, mounted[o]),
                )
            })
            .collect();
        // Table readings from their own stream when shared, so two sessions with the same
        // seed carry identical calibration and tare readings.
        let mut table_rng = opts.table_readings_seed.map(|s| crate::random::run_rng(s, 0x7461_626c));
        for (name, inertia) in &table_sets {
            let t = period_from_inertia(k, *inertia);
            for r in 0..self.repeats {
                let z = match &mut table_rng {
                    Some(g) => g.sample(StandardNormal),
                    None => n(),
                };
                let _ = writeln!(csv, "{name},{},{:.9}", r + 1, t + self.sigma_s * z);
            }
        }
        for (o, (name, inertia)) in body_sets.iter().enumerate() {
            let t = period_from_inertia(k, *inertia);
            let reps = body_repeats.and_then(|b| b.get(o).copied()).unwrap_or(self.repeats);
            for r in 0..reps {
                let _ = writeln!(csv, "{name},{},{:.9}", r + 1, t + self.sigma_s * n());
            }
        }
        let drawn = self.calibration_kg_m2.0 + self.calibration_kg_m2.1 * n();
        let ic = opts.calibration_reported_kg_m2.unwrap_or(drawn);
        let mass = self.mass_kg + self.mass_u_kg * n();
        let com: Vec<f64> = self.com_g_m.iter().map(|c| c + self.com_u_m * n()).collect();
        let mut toml = String::new();
        let _ = writeln!(
            toml,
            "[session]\npayload = \"synthetic\"\ndate = \"-\"\noperator = \"synth\"\n"
        );
        let _ = writeln!(toml, "[mass]\nvalue_kg = {mass:e}\nu_kg = {:e}\n", self.mass_u_kg);
        let _ = writeln!(
            toml,
            "[com]\nvalue_m = [{:e}, {:e}, {:e}]\nu_m = [{:e}, {:e}, {:e}]\n",
            com[0], com[1], com[2], self.com_u_m, self.com_u_m, self.com_u_m
        );
        let _ = writeln!(toml, "[table]\ntimer_u_s = {:e}\n", self.sigma_s);
        let _ = writeln!(
            toml,
            "[table.calibration]\ninertia_kg_m2 = {ic:e}\ninertia_u_kg_m2 = {:e}\nempty_set = \"empty\"\nloaded_set = \"calibration\"\n",
            self.calibration_kg_m2.1
        );
        for name in fixture_names {
            let _ = writeln!(toml, "[[fixture]]\nname = \"{name}\"\ntare_set = \"tare-{name}\"");
            if let Some(d) = self.axis_u_deg {
                let _ = writeln!(toml, "axis_u_deg = {d:e}");
            }
            let _ = writeln!(toml);
        }
        for (o, (axis, f)) in self.axes.iter().enumerate() {
            let p = self.through_g_m[o];
            let _ = writeln!(
                toml,
                "[[orientation]]\nname = \"O{o}\"\nfixture = \"{}\"\naxis = [{:e}, {:e}, {:e}]\nthrough_m = [{:e}, {:e}, {:e}]\n",
                fixture_names[*f], axis[0], axis[1], axis[2], p[0], p[1], p[2]
            );
        }
        let _ = writeln!(toml, "[periods]\nfile = \"{}\"", opts.periods_name);
        std::fs::write(dir.join(&opts.periods_name), csv)?;
        let path = dir.join(&opts.session_name);
        std::fs::write(&path, toml)?;
        Ok(path)
    }
}

impl Truth {
    /// The axis orientation `o` is really mounted on: [`Truth::mounted_axes`], else the
    /// stated axis tilted by two normal angles of `axis_u_deg` (drawn from `n`) in an
    /// orthonormal basis perpendicular to it, else the stated axis.
    fn mounted_axis(&self, o: usize, n: &mut impl FnMut() -> f64) -> Vector3<f64> {
        if let Some(m) = &self.mounted_axes {
            return Vector3::from(m[o]).normalize();
        }
        let u = Vector3::from(self.axes[o].0).normalize();
        let Some(d) = self.axis_u_deg else { return u };
        // Any basis ⊥ u serves: the two tilts are independent and of equal σ.
        let helper = Vector3::new(0.31, 0.52, 0.79);
        let e1 = u.cross(&helper).normalize();
        let e2 = u.cross(&e1);
        let s = d.to_radians();
        let (a, b) = (s * n(), s * n());
        (u * (1.0 - 0.5 * (a * a + b * b)) + e1 * a.sin() + e2 * b.sin()).normalize()
    }
}

/// Options of [`Truth::write_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct WriteOptions {
    /// File name of the session TOML.
    pub session_name: String,
    /// File name of the periods CSV.
    pub periods_name: String,
    /// The calibration body's certificate value (kg·m²) written into the session;
    /// `None` draws it around the truth. Two sessions with the same calibration body
    /// share this value (and its error).
    pub calibration_reported_kg_m2: Option<f64>,
    /// Seed of the calibration and tare readings; two sessions with the same seed have
    /// identical table readings (the table calibrated and tared once for both).
    /// `None` draws them from the session's own generator.
    pub table_readings_seed: Option<u64>,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            session_name: "session.toml".into(),
            periods_name: "periods.csv".into(),
            calibration_reported_kg_m2: None,
            table_readings_seed: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::session::{LoadOptions, Session};
    use crate::measure::{MeasureOptions, measure};
    use crate::random::run_rng;

    /// Fraction of tensor elements whose truth lies inside the reported 95 % interval,
    /// over `n` synthetic sessions drawn around `truth` (linear, Monte Carlo).
    fn coverage(truth: &Truth, n: u64, mc_draws: usize) -> (f64, f64) {
        let dir = tempfile::tempdir().unwrap();
        let (mut hit_lin, mut hit_mc, mut total) = (0, 0, 0);
        for i in 0..n {
            let p = truth.write(dir.path(), &mut run_rng(42, i)).unwrap();
            let s = Session::load(&p, &LoadOptions::default()).unwrap();
            let m = measure(&s, &MeasureOptions { mc_draws, seed: i }).unwrap();
            let mc = m.mc.as_ref().unwrap();
            for k in 0..6 {
                total += 1;
                if (m.tensor[k] - truth.tensor[k]).abs() <= 1.959964 * m.tensor_u[k] {
                    hit_lin += 1;
                }
                if (mc.interval95[k][0]..=mc.interval95[k][1]).contains(&truth.tensor[k]) {
                    hit_mc += 1;
                }
            }
        }
        (hit_lin as f64 / total as f64, hit_mc as f64 / total as f64)
    }

    #[test]
    fn round_trip_recovers_the_tensor_within_its_uncertainty() {
        let t = Truth::example_like();
        let dir = tempfile::tempdir().unwrap();
        let p = t.write(dir.path(), &mut run_rng(1, 1)).unwrap();
        let m = measure(
            &Session::load(&p, &LoadOptions::default()).unwrap(),
            &MeasureOptions { mc_draws: 0, seed: 1 },
        )
        .unwrap();
        for k in 0..6 {
            assert!((m.tensor[k] - t.tensor[k]).abs() < 4.0 * m.tensor_u[k], "element {k}");
        }
    }

    /// Coverage with the other 45° diagonal (x − y flips the sign of the Pxy row) and a
    /// CoM well off the shaft axes, so the parallel-axis correction matters.
    #[test]
    fn coverage_with_other_diagonals_and_offset_com() {
        let mut t = Truth::example_like();
        let r = std::f64::consts::FRAC_1_SQRT_2;
        t.axes[3] = ([r, -r, 0.0], 1);
        t.axes[5] = ([0.0, -r, r], 2);
        t.com_g_m = [4e-3, -3e-3, 6e-3];
        t.through_g_m[2] = [1e-3, 1e-3, 0.0];
        let (lin, mc) = coverage(&t, 60, 4000);
        assert!((0.90..=0.99).contains(&lin), "linear coverage {lin}");
        assert!((0.90..=0.99).contains(&mc), "MC coverage {mc}");
    }

    /// Redundant axes (a seventh, x − y diagonal) are used and the χ² is reported.
    #[test]
    fn redundant_axis_gives_chi2() {
        let mut t = Truth::example_like();
        let r = std::f64::consts::FRAC_1_SQRT_2;
        t.axes.push(([r, -r, 0.0], 1));
        t.through_g_m.push([0.0; 3]);
        let dir = tempfile::tempdir().unwrap();
        let p = t.write(dir.path(), &mut run_rng(3, 3)).unwrap();
        let m = measure(
            &Session::load(&p, &LoadOptions::default()).unwrap(),
            &MeasureOptions { mc_draws: 0, seed: 1 },
        )
        .unwrap();
        let c = m.chi2.unwrap();
        assert_eq!(c.dof, 1);
        assert!(c.value.is_finite() && c.value < 15.0);
    }
}
