//! The end-point stage must never leave a network worse than it found it (issue 20). It
//! continues from the angles-alone fit; on a ten-link arm it once ended at an angle mse of
//! 2.55 rad² where the first stage had 0.029. Its result is kept only if the end point got
//! closer over the rows and the angles stayed with the preselected poses: their mse rose at
//! most [`MAX_ANGLE_MSE_RISE`] times, or stayed within [`FAMILY_ANGLE_MSE`]. Otherwise the
//! first stage's network is restored.

use serde::{Deserialize, Serialize};

/// How far the angles' mse may rise in the end-point stage, as a factor: the stage trades
/// some of the angle fit for the end point.
const MAX_ANGLE_MSE_RISE: f64 = 3.0;

/// An angles' mse the end-point stage may always reach, rad²: an rms of 0.5 rad per joint,
/// the paper's delta of compatibility. Where the angles alone miss the end point by many
/// units (13 on mid-obstacle's rows), the stage raises their mse 7 to 10x, to 0.17-0.23,
/// and brings the miss under 1; the ten-link arm that left its family went to 2.55.
const FAMILY_ANGLE_MSE: f64 = 0.25;

/// A network's fit over the training rows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// Mean squared error of the angles, rad².
    pub angle_mse: f64,
    /// Root mean square end-point miss, length units.
    pub end_point_rms: f64,
}

/// What became of the end-point stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageVerdict {
    /// Whether its network was kept (else the first stage's was restored).
    pub kept: bool,
    /// Why it was not, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The first stage's fit, and the end-point stage's.
    pub before: Fit,
    pub after: Fit,
}

/// Keeps the end-point stage if it brought the end point closer and the angles' mse rose at
/// most [`MAX_ANGLE_MSE_RISE`] times or stayed within [`FAMILY_ANGLE_MSE`]; a stage whose
/// fit is not finite (diverged) is rejected.
pub fn judge(before: Fit, after: Fit) -> StageVerdict {
    let reason = if !(after.angle_mse.is_finite() && after.end_point_rms.is_finite()) {
        Some("the end-point stage diverged (its error is not finite)".to_string())
    } else if after.end_point_rms >= before.end_point_rms {
        Some(format!(
            "the end-point stage did not bring the end point closer (rms {:.4} -> {:.4})",
            before.end_point_rms, after.end_point_rms
        ))
    } else if after.angle_mse > (MAX_ANGLE_MSE_RISE * before.angle_mse).max(FAMILY_ANGLE_MSE) {
        Some(format!(
            "the end-point stage raised the angles' mse {:.1}x ({:.3e} -> {:.3e} rad²), past {MAX_ANGLE_MSE_RISE}x and past {FAMILY_ANGLE_MSE} rad²",
            after.angle_mse / before.angle_mse,
            before.angle_mse,
            after.angle_mse
        ))
    } else {
        None
    };
    StageVerdict {
        kept: reason.is_none(),
        reason,
        before,
        after,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit(angle_mse: f64, end_point_rms: f64) -> Fit {
        Fit {
            angle_mse,
            end_point_rms,
        }
    }

    #[test]
    fn keeps_only_a_closer_end_point_at_a_bounded_angle_cost() {
        let before = fit(0.029, 4.0);
        assert!(judge(before, fit(0.045, 0.2)).kept);
        assert!(
            judge(fit(0.1, 4.0), fit(0.3, 0.2)).kept,
            "exactly 3x is allowed"
        );
        // mid-obstacle: 7x, but still within the family's 0.25 rad².
        assert!(judge(fit(0.025, 13.2), fit(0.169, 0.67)).kept);
        assert!(judge(fit(0.025, 13.2), fit(0.25, 0.67)).kept);
        assert!(!judge(fit(0.025, 13.2), fit(0.26, 0.67)).kept);
        // Past the floor, 3x of a large start is still allowed.
        assert!(judge(fit(0.1, 13.2), fit(0.3, 0.67)).kept);
        // The ten-link case: the angles left their family.
        let v = judge(before, fit(2.55, 0.5));
        assert!(!v.kept);
        assert!(v.reason.as_deref().unwrap().contains("87.9x"), "{v:?}");
        assert!(
            !judge(before, fit(0.03, 4.0)).kept,
            "no gain at the end point"
        );
        assert!(
            !judge(before, fit(0.03, 4.5)).kept,
            "the end point further off"
        );
        assert!(!judge(before, fit(f64::NAN, 0.1)).kept);
        assert!(!judge(before, fit(0.03, f64::INFINITY)).kept);
    }
}
