//! The grid's cells and issue 21's bars (shared with `tests/approach.rs`
//! through `#[path]`).

use std::path::Path;

use delayref::analysis::trace::TraceStats;
use delayref::scenario::Scenario;

/// One cell: the table's stiffness (N/m), friction, the target force 1/α
/// (N) and the table's height above where the plan expects it (m).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct GridCell {
    pub k: f64,
    pub mu: f64,
    pub force: f64,
    pub shift: f64,
}

/// The grid: 5 stiffnesses × 2 frictions × 3 forces × 3 heights,
/// without k = 10³ N/m at 20 N (the 2 cm plan through the arm's stiffness
/// cannot reach it there): 84 cells.
pub fn grid() -> Vec<GridCell> {
    let mut out = Vec::new();
    for k in [1e3, 1e4, 1e5, 1e6, 3e6] {
        for mu in [0.3, 0.6] {
            for force in [5.0, 10.0, 20.0] {
                if k == 1e3 && force == 20.0 {
                    continue;
                }
                for shift in [-0.005, 0.0, 0.005] {
                    out.push(GridCell {
                        k,
                        mu,
                        force,
                        shift,
                    });
                }
            }
        }
    }
    out
}

/// The bundled polishing scenario as committed with the cell's table and
/// α; without `approach`, as it was before issue 21 (no `[drc.approach]`,
/// the 20 Hz rate filter).
pub fn scenario(root: &Path, c: &GridCell, approach: bool) -> Scenario {
    scenario_of(root, "polish_ur5e", c, approach)
}

/// [`scenario`] of the bundled scenario `name` (`polish_ur5e` or
/// `polish_ur5e_elastic`).
pub fn scenario_of(root: &Path, name: &str, c: &GridCell, approach: bool) -> Scenario {
    let mut s = Scenario::load(root.join(format!("scenarios/{name}.toml"))).expect("bundled");
    let b = 0.2 * (c.k * 3.0).sqrt();
    for (field, value) in [
        ("environment[0].stiffness", c.k.to_string()),
        ("environment[0].damping", b.to_string()),
        ("environment[0].friction", c.mu.to_string()),
        // The plate's centre, 2 cm under its top at 0.40 m.
        ("environment[0].position[2]", (0.38 + c.shift).to_string()),
        ("drc.law[0].alpha", (1.0 / c.force).to_string()),
    ] {
        s.set(field, &value).expect("a bundled field");
    }
    if !approach {
        // The scenario before issue 21: no approach, the 20 Hz rate filter.
        s.set("drc.rate_filter", "20.0").expect("a field");
        s.unset("drc.approach").expect("the bundled approach");
    }
    s
}

/// A cell's figures against the bars (all forces × α, i.e. over 1/α).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct CellFigures {
    /// |mean over the passes' interiors · α − 1|.
    pub passes: f64,
    /// |mean over the last half of the contact · α − 1|.
    pub last_half: f64,
    /// Fraction of the time out of contact from 0.5 s after the touch.
    pub out_of_contact: f64,
    /// The largest force over the first 0.5 s after the touch, × α.
    pub touch_peak: f64,
    /// The largest force from 0.5 s after the touch, × α.
    pub late_peak: f64,
    /// α · RMS(ΔF) over the last half of the contact.
    pub chatter: f64,
    /// Completion over the plan's duration (∞: not completed).
    pub completion: f64,
}

/// The bars, in [`CellFigures`]' order.
pub const BARS: [(&str, f64); 7] = [
    ("passes", 0.02),
    ("last_half", 0.03),
    ("out_of_contact", 0.01),
    ("touch_peak", 2.0),
    ("late_peak", 1.3),
    ("chatter", 0.02),
    ("completion", 1.5),
];

impl CellFigures {
    fn values(&self) -> [f64; 7] {
        [
            self.passes,
            self.last_half,
            self.out_of_contact,
            self.touch_peak,
            self.late_peak,
            self.chatter,
            self.completion,
        ]
    }

    /// Its markdown columns, passes to misses.
    pub fn columns(&self) -> String {
        format!(
            "{:.4} | {:.4} | {:.2} % | {:.2} | {:.2} | {:.4} | {:.2} | {}",
            self.passes,
            self.last_half,
            self.out_of_contact * 100.0,
            self.touch_peak,
            self.late_peak,
            self.chatter,
            self.completion,
            self.misses().join(", ")
        )
    }

    /// The bars it misses.
    pub fn misses(&self) -> Vec<&'static str> {
        BARS.iter()
            .zip(self.values())
            .filter(|((_, bar), v)| v.is_nan() || *v > *bar)
            .map(|((name, _), _)| *name)
            .collect()
    }

    /// The largest figure over its bar.
    pub fn worst(&self) -> f64 {
        BARS.iter()
            .zip(self.values())
            .map(|((_, bar), v)| {
                if v.is_finite() {
                    v / bar
                } else {
                    f64::INFINITY
                }
            })
            .fold(0.0, f64::max)
    }
}

/// Runs the cell and measures it.
pub fn run(root: &Path, c: &GridCell, approach: bool) -> Result<CellFigures, String> {
    measure(scenario(root, c, approach), "table", 1.0 / c.force)
}

/// Issue 31's grid: the stiffnesses, frictions and forces of [`grid`], the
/// table where planned (29 cells).
pub fn elastic_grid() -> Vec<GridCell> {
    grid().into_iter().filter(|c| c.shift == 0.0).collect()
}

/// `polish_ur5e_elastic.toml` on cell `c`: as committed (drives with their
/// joint-torque loops), or with `bare` drives (no torque loop, `k_τ = d_τ
/// = 0`) and the force loop at half its rate, 4.5 s⁻¹, which is what bare
/// drives need (`docs/elastic_joints.md`).
pub fn elastic_scenario(root: &Path, c: &GridCell, bare: bool) -> Scenario {
    let mut s = scenario_of(root, "polish_ur5e_elastic", c, true);
    if bare {
        // Every joint the scenario's `[plant.elasticity]` names.
        let springs = s.get("plant.elasticity").expect("bundled springs");
        let joints: Vec<String> = springs
            .as_table()
            .expect("a table by joint")
            .keys()
            .cloned()
            .collect();
        for j in joints {
            for field in ["torque_gain", "torque_damping"] {
                s.set(&format!("plant.elasticity.{j}.{field}"), "0")
                    .expect("a bundled joint");
            }
        }
        s.set("drc.approach.force_loop_rate", "4.5")
            .expect("the bundled approach");
    }
    s
}

/// [`run`] of [`elastic_scenario`].
pub fn run_elastic(root: &Path, c: &GridCell, bare: bool) -> Result<CellFigures, String> {
    measure(elastic_scenario(root, c, bare), "table", 1.0 / c.force)
}

/// A position-streaming cell of issue 31: `polish_ur5e_servo.toml` as
/// committed on a table of stiffness `k` (damping at ζ = 0.1 for 3 kg),
/// its servo at `rate` Hz with `latency` s.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ServoCell {
    pub k: f64,
    pub rate: f64,
    pub latency: f64,
}

/// k ∈ {10⁴, 10⁵, 10⁶} N/m × the 500 Hz / 2 ms and 125 Hz / 8 ms servos.
pub fn servo_grid() -> Vec<ServoCell> {
    let mut out = Vec::new();
    for k in [1e4, 1e5, 1e6] {
        for (rate, latency) in [(500.0, 0.002), (125.0, 0.008)] {
            out.push(ServoCell { k, rate, latency });
        }
    }
    out
}

/// The servo cell's scenario.
pub fn servo_scenario(root: &Path, c: &ServoCell) -> Scenario {
    let mut s = Scenario::load(root.join("scenarios/polish_ur5e_servo.toml")).expect("bundled");
    for (field, value) in [
        ("environment[0].stiffness", c.k.to_string()),
        (
            "environment[0].damping",
            (0.2 * (c.k * 3.0).sqrt()).to_string(),
        ),
        ("plant.servo.rate", c.rate.to_string()),
        ("plant.servo.latency", c.latency.to_string()),
    ] {
        s.set(field, &value).expect("a bundled field");
    }
    s
}

/// [`run`] of a servo cell (1/α = 10 N, the scenario's).
pub fn run_servo(root: &Path, c: &ServoCell) -> Result<CellFigures, String> {
    measure(servo_scenario(root, c), "table", 0.1)
}

/// A servo cell on elastic joints: [`servo_scenario`] with
/// `polish_ur5e_elastic.toml`'s `[plant.elasticity]` (its drives' torque
/// loops, or `bare` drives without them) and its 50 µs step.
pub fn servo_elastic_scenario(root: &Path, c: &ServoCell, bare: bool) -> Scenario {
    let mut s = servo_scenario(root, c);
    let elastic = elastic_scenario(
        root,
        &GridCell {
            k: c.k,
            mu: 0.3,
            force: 10.0,
            shift: 0.0,
        },
        bare,
    );
    let springs = elastic.get("plant.elasticity").expect("bundled springs");
    s.set_value("plant.elasticity", springs)
        .expect("the servo scenario takes springs");
    let dt = elastic.get("sim.dt").expect("the elastic step");
    s.set_value("sim.dt", dt).expect("a step");
    s
}

/// [`run`] of [`servo_elastic_scenario`].
pub fn run_servo_elastic(root: &Path, c: &ServoCell, bare: bool) -> Result<CellFigures, String> {
    measure(servo_elastic_scenario(root, c, bare), "table", 0.1)
}

/// [`run`] with the approach, on a table whose friction sticks
/// (`static_friction` = μ, `contact::stiction`).
pub fn run_sticking(root: &Path, c: &GridCell) -> Result<CellFigures, String> {
    let mut s = scenario(root, c, true);
    s.set("environment[0].static_friction", &c.mu.to_string())
        .map_err(|e| e.to_string())?;
    measure(s, "table", 1.0 / c.force)
}

/// One of the other torque cells on a stiff part: a bundled scenario, its
/// part's stiffness (b at ζ = 0.1 for 3 kg) and its height shift along
/// world z, m; friction and α as bundled.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct OtherCell {
    pub scenario: &'static str,
    pub contact: &'static str,
    pub k: f64,
    pub shift: f64,
}

/// The curved parts at 10⁶ N/m, the part where the plan expects it and
/// 5 mm either way.
pub fn other_cells() -> Vec<OtherCell> {
    let mut out = Vec::new();
    for (scenario, contact) in [
        ("polish_cylinder_ur5e", "cylinder"),
        ("polish_dome_panda", "dome"),
    ] {
        for shift in [-0.005, 0.0, 0.005] {
            out.push(OtherCell {
                scenario,
                contact,
                k: 1e6,
                shift,
            });
        }
    }
    out
}

/// Runs an [`OtherCell`] and measures it.
pub fn run_other(root: &Path, c: &OtherCell) -> Result<CellFigures, String> {
    let mut s = Scenario::load(root.join(format!("scenarios/{}.toml", c.scenario)))
        .map_err(|e| e.to_string())?;
    let z = s
        .get("environment[0].position[2]")
        .and_then(|v| v.as_float())
        .ok_or("no position")?;
    let alpha = s
        .get("drc.law[0].alpha")
        .and_then(|v| v.as_float())
        .ok_or("no alpha")?;
    for (field, value) in [
        ("environment[0].stiffness", c.k.to_string()),
        (
            "environment[0].damping",
            (0.2 * (c.k * 3.0).sqrt()).to_string(),
        ),
        ("environment[0].position[2]", (z + c.shift).to_string()),
    ] {
        s.set(field, &value).map_err(|e| e.to_string())?;
    }
    measure(s, c.contact, alpha)
}

/// Runs a scenario and measures contact `contact` with law slope `alpha`.
pub fn measure(s: Scenario, contact: &str, alpha: f64) -> Result<CellFigures, String> {
    let mut cell = s.build().map_err(|e| e.to_string())?;
    // The plan's duration (the approach slows the run, not the path).
    let plan = cell.path_duration();
    let out = cell.run().map_err(|e| e.to_string())?;
    let rec = &out.recorder;
    let col = |name: &str| rec.column(name).ok_or_else(|| format!("no column {name}"));
    let (t, f) = (col("t")?, rec.force(contact).ok_or("no contact force")?);
    let stats = TraceStats::new(&t, &f, alpha).ok_or("it never touches")?;
    let t0 = stats.first_touch_time;
    let touch_peak = t
        .iter()
        .zip(&f)
        .filter(|(ti, _)| **ti >= t0 && **ti <= t0 + 0.5)
        .map(|(_, f)| *f)
        .fold(0.0, f64::max);
    let late_peak = t
        .iter()
        .zip(&f)
        .filter(|(ti, _)| **ti > t0 + 0.5)
        .map(|(_, f)| *f)
        .fold(0.0, f64::max);
    // The passes' interiors: the reference cruising at the plan's 5 cm/s,
    // in touch, from 0.3 s after each corner.
    let (x, y, z) = (col("xd_x")?, col("xd_y")?, col("xd_z")?);
    let dt = t[1] - t[0];
    let (mut run, mut sum, mut n) = (0usize, 0.0, 0usize);
    for k in 1..t.len() {
        let speed =
            ((x[k] - x[k - 1]).powi(2) + (y[k] - y[k - 1]).powi(2) + (z[k] - z[k - 1]).powi(2))
                .sqrt()
                / dt;
        run = if speed > 0.99 * 0.05 && f[k] > 0.0 {
            run + 1
        } else {
            0
        };
        if run as f64 * dt > 0.3 {
            sum += f[k];
            n += 1;
        }
    }
    let passes = if n > 0 {
        (sum / n as f64 * alpha - 1.0).abs()
    } else {
        f64::INFINITY
    };
    Ok(CellFigures {
        passes,
        last_half: (stats.mean * alpha - 1.0).abs(),
        out_of_contact: stats.out_of_contact,
        touch_peak: touch_peak * alpha,
        late_peak: late_peak * alpha,
        chatter: stats.chatter,
        completion: out
            .summary
            .completion_time
            .map_or(f64::INFINITY, |c| c / plan),
    })
}

/// The report, worst cells first.
pub fn markdown(rows: &[(GridCell, CellFigures)], approach: bool, stiction: bool) -> String {
    let pass = rows.iter().filter(|(_, f)| f.misses().is_empty()).count();
    let (title, setting) = if stiction {
        (
            "with `[drc.approach]` on a table that sticks",
            "the scenario as committed, the table's friction with stiction (`static_friction` = μ: \
             an anchor and a tangential spring as stiff as the normal, `contact::stiction`; \
             `-- --stiction`)",
        )
    } else if approach {
        (
            "with",
            "the scenario as committed (`[drc.approach]`: stiffness bound 3·10⁶ N/m, ± 5 mm; \
             `drc.rate_filter = \"auto\"`)",
        )
    } else {
        (
            "without",
            "the scenario as it was before issue 21 (`[drc.approach]` removed, `drc.rate_filter = 20`)",
        )
    };
    let title = match (approach, stiction) {
        (_, true) => title.to_string(),
        _ => format!("{title} `[drc.approach]`"),
    };
    let mut s = format!(
        "# The polishing grid {title} (issue 21)\n\n\
         Written by `cargo run --release --example polish_grid`: `polish_ur5e.toml` with the table's \
         stiffness, damping (ζ = 0.1 for 3 kg), friction and height and the law's α changed, \
         {setting}, its 16 s at the default \
         1 ms step. Forces are over 1/α. Bars: passes ≤ 0.02, last half ≤ 0.03, out of contact ≤ 1 %, \
         first-touch peak ≤ 2, later peak ≤ 1.3, chatter ≤ 0.02, completion ≤ 1.5× the plan's \
         10.46 s. **{pass}/{n} cells meet every bar.**\n\n\
         | k (N/m) | μ | 1/α (N) | table (mm) | passes | last half | out | touch peak | later peak | chatter | completion | misses |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        n = rows.len()
    );
    for (c, f) in rows {
        s += &format!(
            "| {:.0e} | {} | {} | {:+.0} | {} |\n",
            c.k,
            c.mu,
            c.force,
            c.shift * 1e3,
            f.columns()
        );
    }
    s
}

/// The bundled peg (`peg_insert_panda.toml`, as committed) with its hole
/// at stiffness `k` (damping at ζ = 0.1 for 3 kg), at the default step:
/// issue 21's bars for it are the peg seated with `Σ αᵢ Fᵢ` at the end
/// within 2 % of 1, and the largest force on any contact at most 2× the
/// largest `1/αᵢ`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PegFigures {
    /// The hole's stiffness, N/m.
    pub k: f64,
    /// `Σ αᵢ Fᵢ` over the laws at the end of the run.
    pub seated: f64,
    /// The bottom's force at the end, N.
    pub bottom: f64,
    /// The largest force on any contact, N, and its contact.
    pub peak: (f64, String),
    /// The bottom's largest force, N.
    pub bottom_peak: f64,
    /// `2 max 1/αᵢ`, N.
    pub peak_bar: f64,
}

impl PegFigures {
    /// Whether the peg meets its bars.
    pub fn passes(&self) -> bool {
        self.bottom > 0.0 && (self.seated - 1.0).abs() <= 0.02 && self.peak.0 <= self.peak_bar
    }
}

/// Runs the peg at hole stiffness `k` (see [`PegFigures`]).
pub fn run_peg(root: &Path, k: f64) -> Result<PegFigures, String> {
    let mut s =
        Scenario::load(root.join("scenarios/peg_insert_panda.toml")).map_err(|e| e.to_string())?;
    s.set("hole[0].stiffness", &k.to_string())
        .map_err(|e| e.to_string())?;
    s.set("hole[0].damping", &(0.2 * (k * 3.0).sqrt()).to_string())
        .map_err(|e| e.to_string())?;
    let mut laws = Vec::new();
    for i in 0.. {
        let (Some(c), Some(a)) = (
            s.get(&format!("drc.law[{i}].contact"))
                .and_then(|v| v.as_str().map(str::to_string)),
            s.get(&format!("drc.law[{i}].alpha"))
                .and_then(|v| v.as_float()),
        ) else {
            break;
        };
        laws.push((c, a));
    }
    let summary = s
        .build()
        .map_err(|e| e.to_string())?
        .summary()
        .map_err(|e| e.to_string())?;
    let contact = |name: &str| {
        summary
            .contacts
            .get(name)
            .ok_or(format!("no contact {name}"))
    };
    let mut seated = 0.0;
    let mut peak = (0.0, String::new());
    for (name, alpha) in &laws {
        let c = contact(name)?;
        seated += alpha * c.final_normal_force;
        if c.max_normal_force > peak.0 {
            peak = (c.max_normal_force, name.clone());
        }
    }
    let bottom = contact("hole_bottom")?;
    Ok(PegFigures {
        k,
        seated,
        bottom: bottom.final_normal_force,
        peak,
        bottom_peak: bottom.max_normal_force,
        peak_bar: 2.0 / laws.iter().map(|l| l.1).fold(f64::INFINITY, f64::min),
    })
}

/// The other cells' report.
pub fn other_markdown(rows: &[(OtherCell, CellFigures)], pegs: &[PegFigures]) -> String {
    let pass = rows.iter().filter(|(_, f)| f.misses().is_empty()).count();
    let mut s = format!(
        "# The curved parts on a stiff surface (issue 21)\n\n\
         Written by `cargo run --release --example polish_grid`: the bundled curved-part \
         scenarios as committed, with the part's stiffness at 10⁶ N/m (damping at ζ = 0.1 for \
         3 kg) and its height shifted along world z, friction and α as bundled, their 16 s at \
         the default 1 ms step. Bars as for the polishing grid. **{pass}/{n} cells meet every \
         bar.**\n\n\
         | scenario | k (N/m) | part (mm) | passes | last half | out | touch peak | later peak | chatter | completion | misses |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        n = rows.len()
    );
    for (c, f) in rows {
        s += &format!(
            "| {} | {:.0e} | {:+.0} | {} |\n",
            c.scenario,
            c.k,
            c.shift * 1e3,
            f.columns()
        );
    }
    s += "\n## The peg (`peg_insert_panda.toml`)\n\nAs committed (`[drc.approach]` on the hole's bottom), with the hole's stiffness changed (damping at ζ = 0.1 for 3 kg), at the default 1 ms step. Bars: seated, `Σ αᵢ Fᵢ` at the end within 2 % of 1, and the largest force on any contact at most 2× the largest `1/αᵢ`.\n\n| k (N/m) | Σ αᵢ Fᵢ | bottom at the end (N) | largest force (N) | on | bottom's largest (N) | bar (N) | meets |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for p in pegs {
        s += &format!(
            "| {:.0e} | {:.4} | {:.2} | {:.2} | {} | {:.2} | {:.0} | {} |\n",
            p.k,
            p.seated,
            p.bottom,
            p.peak.0,
            p.peak.1,
            p.bottom_peak,
            p.peak_bar,
            if p.passes() { "yes" } else { "**no**" }
        );
    }
    s
}

/// The sampled-loop analysis of a cell (`delayref stability`'s default).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Predicted {
    /// Stable at every operating point.
    pub stable: bool,
    /// `α_max / α` (None: no bound in the searched range).
    pub margin: Option<f64>,
    /// The deciding point's largest |z| per period.
    pub radius: Option<f64>,
    /// Whether the analysis's own run settles.
    pub run_settles: bool,
}

/// Runs `delayref stability`'s analysis on a scenario.
pub fn predict(s: &Scenario) -> Result<Predicted, String> {
    use delayref::analysis::sampled::{analyze, SampledOptions};
    let cell = s.build().map_err(|e| e.to_string())?;
    let r = analyze(&cell, &SampledOptions::default()).map_err(|e| e.to_string())?;
    Ok(Predicted {
        stable: r.stable,
        margin: r.margin,
        radius: r.decided().spectral_radius,
        run_settles: r.run_settles,
    })
}

/// The cells made to ring on purpose, and the one that stays stable by
/// design, at 10⁶ N/m, μ = 0.6, 1/α = 5 N, the table where planned: (name,
/// field, value).
pub const PURPOSE: [(&str, &str, &str); 2] = [
    (
        "α × 3 (re-planned: the regulation divides by α)",
        "drc.law[0].alpha",
        "0.6",
    ),
    (
        "the loop's rate × 3 (force_loop_rate)",
        "drc.approach.force_loop_rate",
        "27",
    ),
];

/// The on-purpose cell `i` of [`PURPOSE`].
pub fn purpose_scenario(root: &Path, i: usize) -> Scenario {
    let c = GridCell {
        k: 1e6,
        mu: 0.6,
        force: 5.0,
        shift: 0.0,
    };
    let mut s = scenario(root, &c, true);
    s.set(PURPOSE[i].1, PURPOSE[i].2).expect("a field");
    s
}
