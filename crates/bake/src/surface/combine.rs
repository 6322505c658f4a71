//! Combining independent surface bakes of the same objects: the rounds of
//! the viewer's progressive refinement, each with its own seed.
//!
//! The least-squares fit is linear in the sample points' values, so each
//! round's per-vertex coefficients are an independent estimate of the same
//! fitted values, with a variance inversely proportional to the paths
//! behind it, `w = points · paths_per_point`. Rounds combine as the
//! path-weighted mean, as grid rounds do ([`crate::combine`]):
//!
//! ```text
//! c = (w_a c_a + w_b c_b) / (w_a + w_b)
//! σ = sqrt(w_a² σ_a² + w_b² σ_b²) / (w_a + w_b)
//! ```
//!
//! A vertex is valid when either round sampled it (the other's fill is a
//! neighbour mean, weighed in as an estimate of it all the same); the
//! combination counts the points of both.

use ivg_grid::{SurfaceBake, VertexState};

use crate::error::{BakeError, Result};

/// `earlier` and `round` (the same object's bakes on the same mesh) as one
/// bake of both rounds' paths (module doc).
pub fn combine(earlier: &SurfaceBake, round: &SurfaceBake) -> Result<SurfaceBake> {
    check_same(earlier, round)?;
    let weight = |s: &SurfaceBake| s.points as f64 * f64::from(s.paths_per_point);
    let (wa, wb) = (weight(earlier), weight(round));
    let total = (wa + wb).max(f64::MIN_POSITIVE);
    let mean = |a: f32, b: f32| ((wa * f64::from(a) + wb * f64::from(b)) / total) as f32;
    let error =
        |a: f32, b: f32| ((wa * f64::from(a)).powi(2) + (wb * f64::from(b)).powi(2)).sqrt() / total;
    Ok(SurfaceBake {
        coefficients: zip_map(&earlier.coefficients, &round.coefficients, mean),
        std_error: zip_map(&earlier.std_error, &round.std_error, |a, b| {
            error(a, b) as f32
        }),
        state: earlier
            .state
            .iter()
            .zip(&round.state)
            .map(|(&a, &b)| {
                if a == VertexState::Valid || b == VertexState::Valid {
                    VertexState::Valid
                } else {
                    a
                }
            })
            .collect(),
        points: earlier.points + round.points,
        ..earlier.clone()
    })
}

/// Each of `earlier` combined with the bake of the same object in `round`
/// ([`combine`]); bakes of objects only one side has are kept as they are.
pub fn combine_all(earlier: &[SurfaceBake], round: &[SurfaceBake]) -> Result<Vec<SurfaceBake>> {
    round
        .iter()
        .map(|r| match earlier.iter().find(|e| e.object == r.object) {
            Some(e) => combine(e, r),
            None => Ok(r.clone()),
        })
        .chain(
            earlier
                .iter()
                .filter(|e| round.iter().all(|r| r.object != e.object))
                .map(|e| Ok(e.clone())),
        )
        .collect()
}

fn zip_map(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32) -> Vec<f32> {
    a.iter().zip(b).map(|(&x, &y)| f(x, y)).collect()
}

fn check_same(a: &SurfaceBake, b: &SurfaceBake) -> Result<()> {
    let same = a.object == b.object
        && a.basis == b.basis
        && a.positions == b.positions
        && a.coefficients.len() == b.coefficients.len()
        && a.std_error.len() == b.std_error.len()
        && a.state.len() == b.state.len();
    if same {
        Ok(())
    } else {
        Err(BakeError::SurfaceRounds(format!(
            "the bakes of `{}` and `{}` do not combine: another object, basis or mesh",
            a.object, b.object
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ivg_grid::Basis;

    fn bake(value: f32, error: f32, points: u64, state: VertexState) -> SurfaceBake {
        let basis = Basis::HemisphereVector;
        let k = basis.coefficients_per_vertex();
        SurfaceBake {
            object: "bust".into(),
            basis,
            positions: vec![glam::Vec3::ZERO, glam::Vec3::X],
            coefficients: vec![value; 2 * k],
            std_error: vec![error; 2],
            state: vec![state, VertexState::Filled],
            triangles: 1,
            points,
            paths_per_point: 16,
            emissive_direct: Default::default(),
        }
    }

    #[test]
    fn rounds_combine_as_the_path_weighted_mean() {
        // Round two has three times the paths: the mean leans its way and
        // the error falls as for 4× the paths of one with σ = 0.2.
        let a = bake(1.0, 0.2, 100, VertexState::Filled);
        let b = bake(2.0, 0.2 / 3f32.sqrt(), 300, VertexState::Valid);
        let c = combine(&a, &b).unwrap();
        assert!(c.coefficients.iter().all(|&x| (x - 1.75).abs() < 1e-6));
        assert!((c.std_error[0] - 0.1).abs() < 1e-6, "{}", c.std_error[0]);
        assert_eq!(c.state, vec![VertexState::Valid, VertexState::Filled]);
        assert_eq!(c.points, 400);
    }

    #[test]
    fn bakes_of_other_meshes_or_objects_do_not_combine() {
        let a = bake(1.0, 0.1, 10, VertexState::Valid);
        let mut other = a.clone();
        other.positions[1] = glam::Vec3::Y;
        assert!(combine(&a, &other).is_err());
        let mut named = a.clone();
        named.object = "plinth".into();
        assert!(combine(&a, &named).is_err());
        let all = combine_all(std::slice::from_ref(&a), &[named.clone()]).unwrap();
        assert_eq!(all.len(), 2);
    }
}
