//! Accuracy statistics in the form of the paper's tables 1-3.

use crate::{PlanarPose, wrap};

/// Mean, maximum and standard deviation of one component's absolute errors.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ComponentStats {
    /// Mean of `|measured - reference|`.
    pub mean: f64,
    /// Maximum of `|measured - reference|`.
    pub max: f64,
    /// Standard deviation of the signed errors `measured - reference`.
    pub std: f64,
}

/// Statistics of repeated measurements against a reference pose, per component
/// (a, b in mm; phi in rad), as in Neumayr et al. 2011, tables 1-3.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PoseStats {
    /// Component a.
    pub a: ComponentStats,
    /// Component b.
    pub b: ComponentStats,
    /// Component phi.
    pub phi: ComponentStats,
    /// Number of measurements.
    pub count: usize,
}

fn component(errors: &[f64]) -> ComponentStats {
    let n = errors.len().max(1) as f64;
    let mean_abs = errors.iter().map(|e| e.abs()).sum::<f64>() / n;
    let max = errors.iter().map(|e| e.abs()).fold(0.0, f64::max);
    let mean = errors.iter().sum::<f64>() / n;
    let var = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    ComponentStats {
        mean: mean_abs,
        max,
        std: var.sqrt(),
    }
}

/// Table statistics of `measured` against `reference`.
pub fn pose_stats(measured: &[PlanarPose], reference: &PlanarPose) -> PoseStats {
    let ea: Vec<f64> = measured.iter().map(|p| p.a - reference.a).collect();
    let eb: Vec<f64> = measured.iter().map(|p| p.b - reference.b).collect();
    let ep: Vec<f64> = measured
        .iter()
        .map(|p| wrap(p.phi - reference.phi))
        .collect();
    PoseStats {
        a: component(&ea),
        b: component(&eb),
        phi: component(&ep),
        count: measured.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_statistics() {
        let r = PlanarPose::new(0.0, 690.0, 0.0).unwrap();
        let m = [
            PlanarPose::new(0.1, 690.0, 0.001).unwrap(),
            PlanarPose::new(-0.3, 690.2, -0.001).unwrap(),
        ];
        let s = pose_stats(&m, &r);
        assert!((s.a.mean - 0.2).abs() < 1e-12 && (s.a.max - 0.3).abs() < 1e-12);
        assert!((s.b.mean - 0.1).abs() < 1e-9);
        // Signed errors +-0.001: sample std sqrt(2e-6 / 1).
        assert!((s.phi.std - 2e-6f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.count, 2);
    }
}
