//! Installation mistakes as hypotheses: a weight missing, in the mirror hole, in a
//! neighbour hole, or of another part; each one's predicted after-state.

use super::*;

/// The kinds of single installation mistake the diagnosis considers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MistakeKind {
    /// The weight is in a mirror hole: diametrically opposite, at the negated clock
    /// angle, or in the other plane at the same clock position (same radius).
    MirrorHole,
    /// The weight is in the adjacent clock position of the same plane.
    NeighbourHole,
    /// Another catalogue part is in the listed hole.
    WrongPart,
    /// The listed weight is not installed.
    MissingWeight,
    /// A weight not listed is installed in an otherwise empty hole.
    ExtraWeight,
}

impl MistakeKind {
    pub fn label(self) -> &'static str {
        match self {
            Self::MirrorHole => "mirror-hole",
            Self::NeighbourHole => "neighbour-hole",
            Self::WrongPart => "wrong-part",
            Self::MissingWeight => "missing-weight",
            Self::ExtraWeight => "extra-weight",
        }
    }
}

/// One single-mistake hypothesis: the listed (hole, part) and what is actually there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mistake {
    pub kind: MistakeKind,
    /// The hole the record lists (for an extra weight, the hole it is in).
    pub hole: usize,
    /// The part the record lists (for an extra weight, the extra part).
    pub part: usize,
    /// Where the weight actually is (mirror or neighbour hole).
    pub actual_hole: Option<usize>,
    /// The part actually installed (wrong part).
    pub actual_part: Option<usize>,
    /// Which mirror or neighbour ("diametrically opposite", …).
    pub relation: Option<&'static str>,
}

impl Mistake {
    /// The after-state this mistake implies.
    pub(super) fn apply(&self, listed: &[Option<usize>]) -> Vec<Option<usize>> {
        let mut a = listed.to_vec();
        match self.kind {
            MistakeKind::MirrorHole | MistakeKind::NeighbourHole => {
                a[self.hole] = None;
                if let Some(t) = self.actual_hole {
                    a[t] = Some(self.part);
                }
            }
            MistakeKind::WrongPart => a[self.hole] = self.actual_part,
            MistakeKind::MissingWeight => a[self.hole] = None,
            MistakeKind::ExtraWeight => a[self.hole] = Some(self.part),
        }
        a
    }

    /// A sentence for the technician.
    pub fn describe(&self, hw: &Hardware) -> String {
        let (h, p) = (&hw.holes[self.hole].id, &hw.parts[self.part].id);
        match self.kind {
            MistakeKind::MirrorHole | MistakeKind::NeighbourHole => format!(
                "{p} listed in {h} is in {} ({})",
                self.actual_hole.map_or("?", |t| hw.holes[t].id.as_str()),
                self.relation.unwrap_or("")
            ),
            MistakeKind::WrongPart => format!(
                "{h} holds {} instead of {p}",
                self.actual_part.map_or("?", |q| hw.parts[q].id.as_str())
            ),
            MistakeKind::MissingWeight => format!("{p} listed in {h} is not installed"),
            MistakeKind::ExtraWeight => format!("an unlisted {p} is installed in {h}"),
        }
    }
}

/// Clock angle (rad), radius (m) and axial position (m) of a hole.
pub(super) fn polar(p: &Vector3<f64>) -> (f64, f64, f64) {
    (p.y.atan2(p.x), p.x.hypot(p.y), p.z)
}

/// Wraps an angle to (−π, π].
pub(super) fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a.rem_euclid(t);
    if w > std::f64::consts::PI { w - t } else { w }
}

/// The geometric tolerance for "the same place": a quarter of the smallest distance
/// between two holes.
///
/// NOTE: a quarter of the hole spacing tells neighbouring holes apart with margin and
/// still matches positions rounded to 0.1 mm in holes.csv.
pub(super) fn match_tolerance_m(hw: &Hardware) -> f64 {
    let mut d = f64::INFINITY;
    for (i, a) in hw.holes.iter().enumerate() {
        for b in &hw.holes[i + 1..] {
            let x = (a.position_g_m - b.position_g_m).norm();
            if x > 0.0 {
                d = d.min(x);
            }
        }
    }
    if d.is_finite() { 0.25 * d } else { 1e-3 }
}

/// Mirror holes of `h` with their relation: diametrically opposite (same plane, clock
/// angle + 180°), negated clock angle (same plane, y → −y), other plane at the same
/// clock angle — all at the same radius.
pub fn mirror_holes(hw: &Hardware, h: usize) -> Vec<(usize, &'static str)> {
    let tol = match_tolerance_m(hw);
    let p = hw.holes[h].position_g_m;
    let (a, r, _) = polar(&p);
    let mut out = Vec::new();
    let targets: [(Vector3<f64>, &'static str); 2] = [
        (Vector3::new(-p.x, -p.y, p.z), "diametrically opposite"),
        (Vector3::new(p.x, -p.y, p.z), "clock angle mirrored"),
    ];
    for (t, rel) in targets {
        if (t - p).norm() < tol {
            continue;
        }
        if let Some(k) = (0..hw.holes.len())
            .filter(|&k| k != h && (hw.holes[k].position_g_m - t).norm() < tol)
            .min_by(|&x, &y| {
                let dx = (hw.holes[x].position_g_m - t).norm();
                let dy = (hw.holes[y].position_g_m - t).norm();
                dx.total_cmp(&dy)
            })
            && !out.iter().any(|(o, _)| *o == k)
        {
            out.push((k, rel));
        }
    }
    for (k, other) in hw.holes.iter().enumerate() {
        let (ak, rk, _) = polar(&other.position_g_m);
        let in_other_plane = if hw.holes[h].plane.is_empty() || other.plane.is_empty() {
            (other.position_g_m.z - p.z).abs() > tol
        } else {
            other.plane != hw.holes[h].plane
        };
        if k != h
            && in_other_plane
            && (rk - r).abs() < tol
            && wrap(ak - a).abs() * r.max(rk) < tol
            && !out.iter().any(|(o, _)| *o == k)
        {
            out.push((k, "other plane, same clock angle"));
        }
    }
    out
}

/// The neighbouring holes of `h`: the adjacent clock positions on either side in the
/// same plane (same plane name, or the same z when planes are not named) and radius.
pub fn neighbour_holes(hw: &Hardware, h: usize) -> Vec<(usize, &'static str)> {
    let tol = match_tolerance_m(hw);
    let p = hw.holes[h].position_g_m;
    let (a, r, z) = polar(&p);
    let mut best: [Option<(usize, f64)>; 2] = [None, None];
    for (k, other) in hw.holes.iter().enumerate() {
        let (ak, rk, zk) = polar(&other.position_g_m);
        let same_plane = if hw.holes[h].plane.is_empty() || other.plane.is_empty() {
            (zk - z).abs() < tol
        } else {
            other.plane == hw.holes[h].plane
        };
        if k == h || !same_plane || (rk - r).abs() >= tol {
            continue;
        }
        let d = wrap(ak - a);
        let side = usize::from(d < 0.0);
        if d.abs() * r < tol {
            continue;
        }
        if best[side].is_none_or(|(_, bd)| d.abs() < bd) {
            best[side] = Some((k, d.abs()));
        }
    }
    let mut out = Vec::new();
    for (side, rel) in [
        (0, "next clock position, counter-clockwise"),
        (1, "next clock position, clockwise"),
    ] {
        if let Some((k, _)) = best[side]
            && !out.iter().any(|(o, _)| *o == k)
        {
            out.push((k, rel));
        }
    }
    out
}

/// Every single-mistake hypothesis for the listed after-state.
pub fn hypotheses(hw: &Hardware, inst: &Installation) -> Vec<Mistake> {
    let mut out = Vec::new();
    let listed = &inst.after;
    for h in 0..listed.len() {
        let Some(p) = listed[h] else {
            for q in 0..hw.parts.len() {
                if hw.fits(h, q) {
                    out.push(Mistake {
                        kind: MistakeKind::ExtraWeight,
                        hole: h,
                        part: q,
                        actual_hole: None,
                        actual_part: None,
                        relation: None,
                    });
                }
            }
            continue;
        };
        if inst.before[h] == Some(p) {
            // Untouched by this installation.
            continue;
        }
        let base = Mistake {
            kind: MistakeKind::MissingWeight,
            hole: h,
            part: p,
            actual_hole: None,
            actual_part: None,
            relation: None,
        };
        out.push(base.clone());
        for (kind, list) in [
            (MistakeKind::MirrorHole, mirror_holes(hw, h)),
            (MistakeKind::NeighbourHole, neighbour_holes(hw, h)),
        ] {
            for (t, rel) in list {
                if listed[t].is_none() {
                    out.push(Mistake {
                        kind,
                        actual_hole: Some(t),
                        relation: Some(rel),
                        ..base.clone()
                    });
                }
            }
        }
        for q in (0..hw.parts.len()).filter(|&q| q != p && hw.fits(h, q)) {
            out.push(Mistake {
                kind: MistakeKind::WrongPart,
                actual_part: Some(q),
                ..base.clone()
            });
        }
    }
    out
}
