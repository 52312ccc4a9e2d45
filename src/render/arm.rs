//! The arm itself: its poses along the path in one picture (the paper's Fig. 12), and a
//! looping GIF of it moving along the dense path.

use super::{
    ARM, ARM_ALPHA, ARM_LAYOUT, DENSE, GIF_LAYOUT, JOINT, LegendKey, Marker, OBSTACLE, Plot,
    REQUIRED, RenderError, arm_view, draw_area_edge, draw_obstacles, draw_path_points, gif_view,
    save_png, write_file,
};
use crate::scenario::Scenario;
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame};
use std::path::Path;

/// Most frames a GIF gets; more poses are downsampled, keeping the first and last.
pub const MAX_GIF_FRAMES: usize = 150;
/// Fastest frame delay written: GIF counts in 10 ms steps, and viewers slow anything under
/// 20 ms down to 100 ms.
const MIN_FRAME_MS: u32 = 20;

/// Indices of the poses that become frames: all of them up to `max`, else `max` evenly
/// spaced ones from the first to the last.
pub fn frame_indices(n: usize, max: usize) -> Vec<usize> {
    if n <= max {
        return (0..n).collect();
    }
    if max <= 1 {
        return vec![0; max];
    }
    (0..max)
        .map(|k| ((k * (n - 1)) as f64 / (max - 1) as f64).round() as usize)
        .collect()
}

/// Joints p_1..p_{n-1} dark, the end point p_n in the arm's colour.
fn draw_joints(plot: &mut Plot, pose: &[[f64; 2]], joint: f32) {
    if pose.len() > 2 {
        for &p in &pose[1..pose.len() - 1] {
            plot.disc(p, joint, JOINT, 1.0);
        }
    }
    if let Some(&end) = pose.last() {
        plot.disc(end, joint, ARM, 1.0);
    }
}

fn draw_base(plot: &mut Plot, radius: f32) {
    plot.disc([0.0, 0.0], radius, JOINT, 1.0);
}

/// The arm's poses (joint positions p_0..p_n each) over the obstacles and path points.
pub fn arm_png(
    path: &Path,
    scenario: &Scenario,
    poses: &[Vec<[f64; 2]>],
) -> Result<(), RenderError> {
    let title = format!("{}: arm poses along the path", scenario.name);
    let mut plot = Plot::new(ARM_LAYOUT, arm_view(scenario, poses), title);
    draw_area_edge(&mut plot, scenario);
    draw_obstacles(&mut plot, scenario);
    // All links before any joint, so no later pose's link covers an earlier joint.
    for pose in poses {
        plot.polyline(pose, ARM, ARM_ALPHA, 6.0, false);
    }
    for pose in poses {
        draw_joints(&mut plot, pose, 2.5);
    }
    draw_base(&mut plot, 5.0);
    draw_path_points(&mut plot, scenario, 5.0);
    plot.legend(
        LegendKey::Line(ARM, 6.0, ARM_ALPHA),
        format!("arm pose ({})", poses.len()),
    );
    plot.legend(LegendKey::Dot(JOINT), "joint / base");
    plot.legend(LegendKey::Marker(Marker::Cross, REQUIRED), "path point");
    if !scenario.obstacles.is_empty() {
        plot.legend(LegendKey::Patch(OBSTACLE), "obstacle");
    }
    save_png(path, plot.finish())
}

/// The arm moving along `poses` (the dense path), one frame per pose (at most
/// [`MAX_GIF_FRAMES`]), `frame_ms` each, looping; the end point leaves a cyan trail.
pub fn arm_gif(
    path: &Path,
    scenario: &Scenario,
    poses: &[Vec<[f64; 2]>],
    frame_ms: u32,
) -> Result<(), RenderError> {
    if poses.is_empty() {
        return Err(RenderError::Empty {
            path: path.into(),
            what: "no poses for the animation".into(),
        });
    }
    let mut base = Plot::new(GIF_LAYOUT, gif_view(scenario, poses), "");
    draw_area_edge(&mut base, scenario);
    draw_obstacles(&mut base, scenario);
    draw_path_points(&mut base, scenario, 3.5);
    let ends: Vec<[f64; 2]> = poses.iter().filter_map(|p| p.last().copied()).collect();
    let delay = Delay::from_numer_denom_ms(frame_ms.max(MIN_FRAME_MS), 1);
    let encode_err = |source| RenderError::Encode {
        path: path.into(),
        source,
    };
    let mut bytes = Vec::new();
    {
        // Speed 10 of 30: NeuQuant's usual compromise; the frames have few colours anyway.
        let mut gif = GifEncoder::new_with_speed(&mut bytes, 10);
        gif.set_repeat(Repeat::Infinite).map_err(encode_err)?;
        for i in frame_indices(poses.len(), MAX_GIF_FRAMES) {
            let mut frame = base.clone();
            frame.polyline(
                &ends[..=i.min(ends.len().saturating_sub(1))],
                DENSE,
                1.0,
                1.5,
                false,
            );
            frame.polyline(&poses[i], ARM, 1.0, 4.0, false);
            draw_joints(&mut frame, &poses[i], 2.0);
            draw_base(&mut frame, 3.5);
            frame.set_title(format!("{}: pose {}/{}", scenario.name, i + 1, poses.len()));
            let img = frame.finish();
            gif.encode_frame(Frame::from_parts(img, 0, 0, delay))
                .map_err(encode_err)?;
        }
    }
    write_file(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_downsampled_evenly_keeping_both_ends() {
        assert_eq!(frame_indices(3, 150), [0, 1, 2]);
        let f = frame_indices(1000, 150);
        assert_eq!(f.len(), 150);
        assert_eq!((f[0], f[149]), (0, 999));
        assert!(f.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(frame_indices(5, 1), [0]);
    }
}
