//! `delayref stability` without `--continuous`: the sampled analysis.

use std::io::Write;

use super::{CliError, StabilityArgs};
use delayref::analysis::sampled::{
    self, OperatingKind, SampledOptions, SampledReport, Verification,
};
use delayref::cell::Cell;

/// The report and, with `--verify`, its check, as `--json` prints them,
/// with the approach the cell plans and the rate filter it runs.
#[derive(serde::Serialize)]
struct Json<'a> {
    #[serde(flatten)]
    report: &'a SampledReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    verification: Option<&'a Verification>,
    #[serde(skip_serializing_if = "Option::is_none")]
    approach: Option<Approach<'a>>,
    /// The rate filter's cut-off, Hz (absent: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    rate_filter_hz: Option<f64>,
}

/// `[drc.approach]`'s plan, its regulated force loop's rate (s⁻¹) and the
/// cut-off `drc.rate_filter = "auto"` takes from it (Hz).
#[derive(serde::Serialize)]
struct Approach<'a> {
    #[serde(flatten)]
    plan: &'a delayref::drc::approach::ApproachPlan,
    force_loop_rate: Option<f64>,
    auto_rate_filter_hz: Option<f64>,
}

pub(super) fn run(
    args: &StabilityArgs,
    cell: &Cell,
    range: Option<(f64, f64)>,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let mut opts = SampledOptions {
        alpha_range: range,
        at: args.at,
        ..SampledOptions::default()
    };
    if let Some(cap) = args.latency_cap {
        opts.latency_cap = cap;
    }
    let analysis = |source| CliError::Sampled {
        scenario: args.scenario.clone(),
        source,
    };
    let r = sampled::analyze(cell, &opts).map_err(analysis)?;
    let v = if args.verify {
        Some(sampled::verify(cell, &r, &opts).map_err(analysis)?)
    } else {
        None
    };
    let j = Json {
        report: &r,
        verification: v.as_ref(),
        approach: cell.approach().map(|plan| Approach {
            plan,
            force_loop_rate: plan.force_loop_rate(),
            auto_rate_filter_hz: plan.auto_rate_filter(),
        }),
        rate_filter_hz: cell
            .controller()
            .rate_filter_time_constant()
            .map(|tau| 1.0 / (2.0 * std::f64::consts::PI * tau)),
    };
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)?;
        let file = std::fs::File::create(dir.join("stability.json"))?;
        serde_json::to_writer_pretty(std::io::BufWriter::new(file), &j)?;
    }
    if args.json {
        serde_json::to_writer_pretty(&mut *out, &j)?;
        writeln!(out)?;
        return Ok(());
    }
    text(&r, out)?;
    if let Some(v) = &v {
        verification(v, out)?;
    }
    Ok(())
}

fn text(r: &SampledReport, out: &mut dyn Write) -> Result<(), CliError> {
    writeln!(
        out,
        "sampled-loop analysis: the map of one control period ({} ms), as the simulator runs it",
        r.period * 1e3
    )?;
    if r.noise_removed {
        writeln!(
            out,
            "noise left out (actuators, wrist sensor, joint torques): the run and the map are of the noise-free loop"
        )?;
    }
    let run = match (&r.run, r.run_settles) {
        (Some(s), settles) => format!(
            "the run as configured {}: chatter {:.4}, out of contact {:.2} %, peak {:.3} N",
            if settles {
                "settles"
            } else {
                "does not settle"
            },
            s.chatter,
            100.0 * s.out_of_contact,
            s.peak
        ),
        (None, _) => "the run never touches".into(),
    };
    writeln!(out, "{run}")?;
    if let Some(c) = &r.limit_cycle {
        writeln!(out, "limit cycle over the last half of the contact: amplitude {:.3} N about {:.3} N ({:.3}–{:.3} N), {:.1} Hz, chatter {:.3}, out of contact {:.1} %", c.amplitude, c.mean_force, c.min_force, c.max_force, c.frequency_hz, c.chatter, 100.0 * c.out_of_contact)?;
        if r.stable {
            writeln!(out, "  the fixed points below are stable, but the run does not reach them: it ends in this cycle (one the linearisation cannot see, such as a stiff contact's first impact bouncing on)")?;
        }
    }
    for (k, p) in r.points.iter().enumerate() {
        point(p, k == r.deciding, out)?;
    }
    writeln!(
        out,
        "verdict: {}",
        if r.stable {
            "stable (every operating point)"
        } else {
            "unstable"
        }
    )?;
    match r.alpha_max {
        Some(a) => writeln!(out, "α_max = {a:.6} 1/(N·s): smallest regulable force {:.4} N; configured α = {} (margin ×{:.3})", 1.0 / a, r.alpha, a / r.alpha)?,
        None => writeln!(out, "no α bound in the searched range [{:.6}, {:.6}] 1/(N·s) (configured α = {})", r.alpha_range[0], r.alpha_range[1], r.alpha)?,
    }
    if let Some(l) = &r.latency_margin {
        match l.periods {
            Some(0) => writeln!(out, "latency margin: none (unstable as configured)")?,
            Some(d) => writeln!(out, "latency margin: unstable with {d} control periods ({:.1} ms) of latency added (the actuators', or a position-streaming arm's servo's; |z| = {:.4} there)", l.seconds.unwrap_or(f64::NAN) * 1e3, l.spectral_radius)?,
            None => writeln!(out, "latency margin: stable up to {} control periods of added latency (the cap; |z| = {:.4} there)", l.cap, l.spectral_radius)?,
        }
    }
    Ok(())
}

fn point(p: &sampled::PointReport, deciding: bool, out: &mut dyn Write) -> Result<(), CliError> {
    let mark = if deciding { " (deciding)" } else { "" };
    let Some(op) = &p.operating_point else {
        writeln!(out, "operating point at t = {:.3} s{mark}: no fixed point in touch: the loop has no equilibrium there (a limit cycle or an intermittent contact)", p.t)?;
        return Ok(());
    };
    let kind = match op.kind {
        OperatingKind::Sliding { velocity } => format!(
            "sliding at [{:.4}, {:.4}, {:.4}] m/s (frozen time, the surface moving under the tool)",
            velocity[0], velocity[1], velocity[2]
        ),
        OperatingKind::AtRest => "at rest (the last tick in touch)".into(),
    };
    writeln!(
        out,
        "operating point{mark}: {kind} at t = {:.3} s, l = {:.4} s, forces {:?}; {} states ({} read by the next period)",
        op.t, op.path_variable, op.forces, op.states[0], op.states[1]
    )?;
    if op.total_rate < 1.0 - 1e-3 {
        writeln!(out, "  the delay does not regulate here: Σ c(F) = {:.4} < 1, the path presses less than the laws' force (or has ended) and sets the force itself", op.total_rate)?;
    }
    writeln!(
        out,
        "  largest |z| = {:.6} per period: {}",
        p.spectral_radius.unwrap_or(f64::NAN),
        if p.stable { "stable" } else { "unstable" }
    )?;
    if deciding {
        for m in p.multipliers.iter().take(6) {
            writeln!(
                out,
                "    z = {:+.6} {:+.6}i  |z| = {:.6}  ({:.2} Hz, ζ = {:.4}){}",
                m.z[0],
                m.z[1],
                m.magnitude,
                m.frequency_hz,
                m.damping_ratio,
                if m.neutral() { " neutral" } else { "" }
            )?;
        }
    }
    if let Some(m) = &p.dominant_mode {
        writeln!(out, "  dominant mode: {:.2} Hz, ζ = {:.4}, mostly joint '{}', tool motion {:?}, share q/q̇/other {:.2}/{:.2}/{:.2}", m.multiplier.frequency_hz, m.multiplier.damping_ratio, m.joint, m.task_direction.map(|x| (x * 1e3).round() / 1e3), m.share[0], m.share[1], m.share[2])?;
    }
    match p.alpha_max {
        Some(a) => writeln!(out, "  α_max here = {a:.6} 1/(N·s)")?,
        None => writeln!(out, "  no α bound here in the searched range")?,
    }
    Ok(())
}

fn verification(v: &Verification, out: &mut dyn Write) -> Result<(), CliError> {
    if let Some(d) = &v.decay {
        writeln!(
            out,
            "verify: the dominant mode's rate per period, predicted ln|z| = {:.6}, measured {:.6} over {} periods",
            d.predicted, d.measured, d.periods
        )?;
    }
    for r in &v.runs {
        writeln!(
            out,
            "verify: at {:.1}× α_max (α = {:.5}) the run {} (chatter {:.4}, out of contact {:.2} %): {}",
            r.factor,
            r.alpha,
            if r.settles { "settles" } else { "does not settle" },
            r.chatter,
            100.0 * r.out_of_contact,
            if r.agrees { "as predicted" } else { "NOT as predicted" }
        )?;
    }
    Ok(())
}
