//! The page: the template (`page.html`) with three.js, its orbit controls,
//! the viewer (`viewer.js`) and the scene inlined.

use std::path::Path;

use super::encode;
use super::frames::Run;
use super::scene::{self, Scene};
use super::{ReplayError, ReplayOptions};

const TEMPLATE: &str = include_str!("page.html");
const THREE: &str = include_str!("../../../vendor/three-0.147.0/three.min.js");
const ORBIT: &str = include_str!("../../../vendor/three-0.147.0/OrbitControls.js");
const VIEWER: &str = include_str!("viewer.js");

/// The element whose text the page sets, when opened with `#t=SECONDS`, to
/// the test hook's JSON report: the time shown, the robot's bounding box
/// on screen (`box`: `x0 y0 x1 y1` px and the `canvas` size), the
/// JavaScript errors caught, and the counts of meshes, their triangles and
/// placeholders. `window.delayrefReplay` gives the same from a script.
pub const TEST_HOOK: &str = "hook";

/// The page's text, the first run's frame count and the warnings.
// About 80 lines: the page assembled in its order (runs, meshes, frames,
// warnings, the script), each part a call; what remains is the glue.
pub(super) fn page(
    dirs: &[&Path],
    options: &ReplayOptions,
) -> Result<(String, usize, Vec<String>), ReplayError> {
    match dirs.len() {
        0 => return Err(ReplayError::NoRun),
        1 | 2 => {}
        n => return Err(ReplayError::TooManyRuns(n)),
    }
    let runs = dirs
        .iter()
        .map(|d| Run::load(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &runs[0];
    if let Some(other) = runs.get(1) {
        if other.joints() != first.joints() {
            return Err(ReplayError::DifferentRobots {
                a: first.dir.clone(),
                b: other.dir.clone(),
                joints_a: first.joints(),
                joints_b: other.joints(),
            });
        }
    }
    let robot = scene::robot(first.cell.model(), first.cell.tool());
    let centre = first.centre();
    let path = first.cell.controller().path();
    let n = options.path_samples.max(2);
    let planned: Vec<f64> = (0..n)
        .flat_map(|i| {
            let l = path.duration() * i as f64 / (n - 1) as f64;
            let p = path.sample(l).position;
            [p.x, p.y, p.z]
        })
        .collect();
    let reach = planned
        .chunks(3)
        .map(|p| (nalgebra::Vector3::new(p[0], p[1], p[2]) - centre).norm())
        .fold(0.0, f64::max);
    let peak = runs.iter().map(Run::peak_force).fold(0.0, f64::max);
    let mut frames = Vec::new();
    let mut count = 0;
    for (k, run) in runs.iter().enumerate() {
        let (f, n) = run.frames(options, &robot.parts)?;
        if k == 0 {
            count = n;
        }
        frames.push(f);
    }
    let title = dirs
        .iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(" over ");
    let (shapes, mut meshes, warnings) = (robot.shapes, robot.meshes, robot.warnings);
    let objects = scene::objects(
        first.cell.simulator().contacts().objects(),
        &centre,
        &mut meshes,
    );
    let scene = Scene {
        title: title.clone(),
        shapes,
        meshes,
        objects,
        planned: encode::floats(planned),
        extent: (3.0 * reach).clamp(0.4, 2.0),
        // The largest force drawn 15 cm long.
        newton: if peak > 0.0 { 0.15 / peak } else { 0.01 },
        warnings: warnings.clone(),
        runs: frames,
    };
    let json = serde_json::to_string(&scene).unwrap_or_else(|_| "{}".into());
    let legend = if runs.len() > 1 {
        " · translucent green robot, green and purple lines, dashed plot: the second run"
    } else {
        ""
    };
    let html = TEMPLATE
        .replace("__TITLE__", &escape_html(&title))
        .replace("__LEGEND__", legend)
        .replace("__THREE__", THREE)
        .replace("__ORBIT__", ORBIT)
        .replace("__VIEWER__", VIEWER)
        // Inside <script>, "</" would end the element.
        .replace("__SCENE__", &json.replace("</", "<\\/"));
    Ok((html, count, warnings))
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
