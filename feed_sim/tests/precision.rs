//! Issue 11, "What it must show": the targets on `feed_sim::precision`'s runs of
//! `launch_scripts/params/precision.yaml` (its module documentation says how they are judged).
//! Plants: gain ×0.7, ×1.0, ×1.3 and damping ×2. Each run is a few milliseconds of CPU.

use feed_sim::precision::*;
use feed_sim::{ClosedLoop, SimArgs, SimSetup};

#[test]
fn pole_placement_tracks_the_sine_within_hundredths_of_a_millimetre_at_every_friction_level() {
    for level in FRICTION_LEVELS {
        let run = worst_over_phases(&format!("PP, friction ×{level}"), &friction_sets(level), 1000.0, 20.0, |r| r.tracking_peak_mm);
        println!("{}: r − y peak {:.4} mm", run.label, run.tracking_peak_mm);
        let bound = if level == 0.0 { 0.005 } else { 0.05 };
        assert!(run.tracking_peak_mm <= bound, "{run:?}");
    }
}

#[test]
fn the_papers_design_is_far_off_so_these_tests_can_fail() {
    let args = SimArgs { reference_yaml: Some(sine(0.0)), duration_s: Some(20.0), ..SimArgs::default() };
    let s = feed_sim::run(&SimSetup::from_args(&args).unwrap(), |_| {}).unwrap().summary;
    assert!(s.metrics.tracking_error_m.peak_last_2s > 5e-3, "paper.yaml: {}", s.metrics.tracking_error_m.peak_last_2s);
}

#[test]
fn a_10_mm_step_under_friction_settles_to_5_um() {
    for level in [0.5, 1.0, 2.0] {
        let run = simulate(format!("step, friction ×{level}"), &friction_sets(level), "{waveform: step, amplitude: 0.01}", 2.0);
        println!("{}: |r − y| over the last 0.5 s ≤ {:.4} mm", run.label, run.tracking_peak_last_500ms_mm);
        assert!(run.tracking_peak_last_500ms_mm <= 0.005, "{run:?}");
    }
}

#[test]
fn input_disturbance_stiffness_is_below_a_hundredth_of_a_millimetre_per_volt() {
    let no_friction = friction_sets(0.0);
    for disturbance_v in [1.0f64, -2.0] {
        let extra = [no_friction[0].clone(), no_friction[1].clone(), format!("feed_plant_sim.disturbance_v={disturbance_v}")];
        let run = simulate(format!("hold, {disturbance_v} V"), &extra, "{waveform: hold, offset: 0.0}", 2.0);
        let stiffness = run.tracking_peak_last_500ms_mm / disturbance_v.abs();
        println!("{}: {stiffness:.5} mm/V", run.label);
        assert!(stiffness <= 0.01, "{run:?}");
        // The paper's reduced-order observer: ≈ 3 mm/V (the note's figure), so the test can fail.
        let paper = simulate(
            format!("hold, {disturbance_v} V, paper's observer"),
            &sets(&["feed_controller.observer.kind=reduced_order", "feed_controller.friction_compensation.mode=off"], &extra),
            "{waveform: hold, offset: 0.0}",
            2.0,
        );
        assert!(paper.tracking_peak_last_500ms_mm / disturbance_v.abs() > 1.0, "{paper:?}");
    }
}

#[test]
fn least_squares_mrac_without_friction_converges_within_0_2_s_on_every_plant_from_both_starts() {
    let no_friction = friction_sets(0.0);
    for (plant, plant_set) in PLANTS {
        for (start, start_set) in [("θ(0) = 0", COLD), ("warm start", WARM)] {
            let label = format!("LS-MRAC, {plant}, {start}, no friction");
            let run = simulate(label, &sets(&[MRAC, plant_set, start_set], &no_friction), &sine(0.0), 20.0);
            println!(
                "{}: e0 < 0.01 mm from {:.3} s, peak last 2 s {:.4} mm, start-up peak {:.3} mm, {} saturated samples",
                run.label, run.last_model_above_10um_s, run.model_peak_mm, run.model_peak_all_mm, run.saturated_samples
            );
            assert!(run.last_model_above_10um_s < 0.2, "{run:?}");
            assert!(run.model_peak_mm < 0.01, "{run:?}");
            if start_set == COLD {
                assert!(run.model_peak_all_mm <= 5.0 && run.saturated_samples <= 50, "{run:?}");
            } else {
                assert!(run.model_peak_all_mm <= 0.2, "{run:?}");
            }
            assert_eq!(run.guard_trips, 0, "{run:?}");
        }
    }
}

#[test]
fn least_squares_mrac_with_friction_follows_its_model_within_0_05_mm() {
    // On the paper's sine (phase 0); other phases are in the matrix below.
    for level in [0.5, 1.0, 2.0] {
        for (start, start_set) in [("θ(0) = 0", COLD), ("warm start", WARM)] {
            let label = format!("LS-MRAC, friction ×{level}, {start}");
            let run = simulate(label, &sets(&[MRAC, start_set], &friction_sets(level)), &sine(0.0), 20.0);
            println!(
                "{}: e0 peak {:.4} mm, below 0.1 mm from {:.3} s, {} guard trips",
                run.label, run.model_peak_mm, run.last_model_above_100um_s, run.guard_trips
            );
            assert!(run.model_peak_mm <= 0.05, "{run:?}");
            assert!(run.last_model_above_100um_s < 0.5, "{run:?}");
            assert_eq!(run.guard_trips, 0, "{run:?}");
        }
    }
}

#[test]
fn at_2_khz_with_nominal_friction() {
    let mut extra = rate_sets(2000.0).to_vec();
    extra.extend(friction_sets(1.0));
    let pp = worst_over_phases("PP, 2 kHz", &extra, 2000.0, 20.0, |r| r.tracking_peak_mm);
    println!("{}: r − y {:.4} mm", pp.label, pp.tracking_peak_mm);
    assert!(pp.tracking_peak_mm <= 0.04, "{pp:?}");
    let mrac = worst_over_phases("LS-MRAC, 2 kHz", &sets(&[MRAC], &extra), 2000.0, 20.0, |r| r.model_peak_mm);
    println!("{}: e0 {:.4} mm", mrac.label, mrac.model_peak_mm);
    assert!(mrac.model_peak_mm <= 0.025, "{mrac:?}");
}

/// The matrix: plants × starts × friction levels × phases × rates, for least-squares MRAC and
/// (without the starts) pole placement, 5 s each (divergence shows within a second), on two
/// threads. Every run must stay bounded; pole placement and friction-free least squares without
/// the guard.
#[test]
fn no_divergence_anywhere_in_the_matrix() {
    let mut cases: Vec<(String, Vec<String>, String)> = Vec::new();
    for rate in [1000.0, 2000.0, 4000.0] {
        for (plant, plant_set) in PLANTS {
            for level in FRICTION_LEVELS {
                for q in [0, 2] {
                    let mut extra = rate_sets(rate).to_vec();
                    extra.extend(friction_sets(level));
                    let reference = sine(phase(q, rate));
                    for (start, start_set) in [("cold", COLD), ("warm", WARM)] {
                        let label = format!("LS-MRAC {rate} Hz, {plant}, friction ×{level}, phase {q}/4, {start}");
                        cases.push((label, sets(&[MRAC, plant_set, start_set], &extra), reference.clone()));
                    }
                    let label = format!("PP {rate} Hz, {plant}, friction ×{level}, phase {q}/4");
                    cases.push((label, sets(&[plant_set], &extra), reference));
                }
            }
        }
    }
    let results: Vec<Run> = std::thread::scope(|scope| {
        let chunks: Vec<_> = cases.chunks(cases.len().div_ceil(2)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| scope.spawn(move || chunk.iter().map(|(l, s, r)| simulate(l.clone(), s, r, 5.0)).collect::<Vec<_>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(results.len(), cases.len());
    let worst_mrac = results.iter().filter(|r| r.label.starts_with("LS")).map(|r| r.model_peak_mm).fold(0.0, f64::max);
    let worst_pp = results.iter().filter(|r| r.label.starts_with("PP")).map(|r| r.tracking_peak_mm).fold(0.0, f64::max);
    println!("{} runs: worst LS-MRAC e0 (last 2 s of 5) {worst_mrac:.4} mm, worst PP r − y {worst_pp:.4} mm", results.len());
    let is_mrac = |r: &Run| r.label.starts_with("LS");
    let guarded: Vec<&Run> = results.iter().filter(|r| is_mrac(r) && r.guard_trips > 0).collect();
    let off: Vec<&Run> = results.iter().filter(|r| is_mrac(r) && r.model_peak_mm >= 0.1).collect();
    for r in guarded.iter().chain(&off) {
        println!("needs attention: {}: {} guard trips, e0 {:.3} mm (last 2 s of 5)", r.label, r.guard_trips, r.model_peak_mm);
    }
    let mrac_runs = results.iter().filter(|r| is_mrac(r)).count();
    println!("LS-MRAC: guard acted in {} of {mrac_runs} runs, e0 ≥ 0.1 mm at the end in {}", guarded.len(), off.len());
    for run in &results {
        // Bounded everywhere: the guard restarts the model error from 0 whenever it passes 20 mm.
        assert!(run.finite, "{run:?}");
        if is_mrac(run) {
            assert!(run.model_peak_all_mm <= 25.0, "{run:?}");
            assert!(run.tracking_peak_mm < 60.0, "{run:?}");
        } else {
            assert_eq!(run.guard_trips, 0, "{run:?}");
            assert!(run.tracking_peak_mm < 0.2, "{run:?}");
        }
    }
    // Every least-squares run ends following its model within 0.1 mm. The guard acts only in the
    // start-up from θ(0) = 0 on the ×1.3 plant with friction ×2 at 1 kHz (2 of 192 runs; it
    // restarts the estimate from θ* a few times in the first second, then e0 ≤ 0.04 mm).
    assert!(off.is_empty(), "{off:?}");
    let known = |r: &&Run| r.label.starts_with("LS-MRAC 1000 Hz, gain ×1.3, friction ×2,") && r.label.ends_with("cold");
    assert!(guarded.iter().all(known), "{guarded:?}");
    assert!(guarded.len() <= 2, "the guard acted in {} of {mrac_runs} runs", guarded.len());
}

#[test]
fn the_divergence_guard_catches_least_squares_without_its_friction_regressor() {
    // Without the Coulomb regressors the fast estimator fits friction as model error and
    // diverges (8 of 8 cases in the team's simulation): the guard must catch it, say so, and keep
    // the loop bounded, with either fallback.
    for fallback in ["warm_start", "gradient"] {
        let extra = [
            "feed_controller.mrac.friction_regressor=false".to_string(),
            format!("feed_controller.mrac.guard.fallback={fallback}"),
        ];
        let run = simulate(format!("LS-MRAC without friction regressor, fallback {fallback}"), &sets(&[MRAC], &extra), &sine(0.0), 10.0);
        println!("{}: {} trips, e0 peak {:.3} mm overall", run.label, run.guard_trips, run.model_peak_all_mm);
        assert!(run.guard_trips >= 1 && run.fallback_active, "{run:?}");
        assert!(run.finite, "{run:?}");
        // The guard's bound is 20 mm; the model error restarts from 0 at each trip.
        assert!(run.model_peak_all_mm <= 20.0 + 5.0, "{run:?}");
        if fallback == "gradient" {
            // Least squares diverges once; the gradient law from θ* with unmodelled friction
            // passes the bound once more in its own transient, then stays within it.
            assert!(run.guard_trips <= 2 && run.model_peak_mm < 0.1, "the gradient law keeps the loop bounded: {run:?}");
        }
    }
}

#[test]
fn live_switches_of_the_new_parameters_are_bumpless() {
    let changes = [
        "4:feed_controller.observer.kind=reduced_order",
        "5:feed_controller.observer.kind=extended_state",
        "6:feed_controller.friction_compensation.mode=fixed",
        "7:feed_controller.pole_placement.integral=true",
        "8:feed_controller.mrac.adaptation_law=gradient",
        "8.5:feed_controller.controller=mrac",
        "12:feed_controller.controller=pole_placement",
    ];
    let args = SimArgs {
        params_files: vec![precision_yaml()],
        at: changes.iter().map(|s| s.to_string()).collect(),
        reference_yaml: Some(sine(0.0)),
        duration_s: Some(14.0),
        ..SimArgs::default()
    };
    let switch_times: Vec<f64> = changes.iter().map(|c| c.split(':').next().unwrap().parse().unwrap()).collect();
    let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
    let mut samples: Vec<(f64, f64, f64)> = Vec::new();
    for _ in 0..sim.steps_for(14.0) {
        let r = sim.step();
        assert!(r.output.command_v.is_finite());
        samples.push((r.stamp_ns as f64 * 1e-9, r.output.command_v, r.output.tracking_error_m.abs() * 1e3));
    }
    let jump = |from: f64, to: f64| {
        samples.windows(2).filter(|w| w[1].0 >= from && w[1].0 < to).map(|w| (w[1].1 - w[0].1).abs()).fold(0.0, f64::max)
    };
    for ts in switch_times {
        // The command's change in the samples right after the switch, against the largest
        // sample-to-sample change either configuration makes on its own in the half second
        // before and after (reversals with friction compensation, integral action and the ESO's
        // quantisation noise step it by up to ≈ 2.5 V): the switch adds no step of its own.
        let (at, before, after) = (jump(ts, ts + 0.003), jump(ts - 0.5, ts), jump(ts + 0.003, ts + 0.5));
        println!("switch at {ts} s: command step {at:.3} V (on their own: before ≤ {before:.3} V, after ≤ {after:.3} V)");
        assert!(at <= before.max(after) + 0.2, "switch at {ts} s: {at} V against {before} / {after} V");
    }
    let worst_tracking_mm = samples.iter().filter(|s| s.0 > 1.0).map(|s| s.2).fold(0.0, f64::max);
    // MRAC follows its (lagging) model: 4.1 mm; anything beyond is a switching transient.
    assert!(worst_tracking_mm < 6.0, "{worst_tracking_mm} mm");
}

#[test]
fn a_live_switch_from_pole_placement_to_least_squares_mrac_is_bumpless() {
    // Pole placement (precision.yaml) tracks within 0.03 mm; least-squares MRAC follows its
    // lagging model, |r − y| = 50·|1 − Wm(j4π)| = 4.087 mm. Taking over the running axis (θ*,
    // P = R0⁻¹) the tracking error may grow only to MRAC's own lag plus a small transient; before
    // the estimator relaxed towards θ* (see least_squares.rs) it diverged here (≈ 33 mm, guard).
    let args = SimArgs {
        params_files: vec![precision_yaml()],
        at: vec!["4:feed_controller.controller=mrac".to_string()],
        reference_yaml: Some(sine(0.0)),
        duration_s: Some(8.0),
        ..SimArgs::default()
    };
    let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
    let (mut worst_mm, mut worst_model_mm, mut last) = (0.0f64, 0.0f64, None);
    for _ in 0..sim.steps_for(8.0) {
        let r = sim.step();
        if r.stamp_ns as f64 * 1e-9 > 4.0 {
            worst_mm = worst_mm.max(r.output.tracking_error_m.abs() * 1e3);
            worst_model_mm = worst_model_mm.max(r.output.model_error_m.abs() * 1e3);
        }
        last = Some(r.output);
    }
    let last = last.unwrap();
    println!(
        "PP → LS-MRAC at 4 s: largest |r − y| {worst_mm:.3} mm (MRAC's own 4.087 mm), largest e0 {worst_model_mm:.4} mm; e0 at 8 s {:.4} mm",
        last.model_error_m * 1e3
    );
    assert!(worst_mm < 4.087 + 0.25, "{worst_mm} mm");
    // e0 restarts from 0 at the switch (ym = y) and the model then settles onto its own lag
    // behind r: up to ≈ 3.5 mm of e0 with the axis itself never further from r than above.
    assert!(worst_model_mm < 4.087, "{worst_model_mm} mm");
    assert_eq!(last.mrac_guard_trips, 0);
    assert!(last.model_error_m.abs() < 0.05e-3, "{}", last.model_error_m);
}

/// Live switches to and from the new laws while tracking the paper's sine with friction: after
/// each switch |r − y| stays within the worse of the two configurations' steady errors (the peak
/// over the second before the switch, and the one over the last second before the next) plus a
/// small transient.
#[test]
fn live_switches_to_and_from_least_squares_mrac_keep_the_tracking_error() {
    let changes = [
        "3:feed_controller.controller=mrac",
        "6:feed_controller.mrac.adaptation_law=gradient",
        "9.1:feed_controller.mrac.adaptation_law=least_squares",
        "12:feed_controller.controller=pole_placement",
        "15:feed_controller.observer.kind=reduced_order",
        "18:feed_controller.observer.kind=extended_state",
        "21:feed_controller.friction_compensation.mode=fixed",
        "24:feed_controller.friction_compensation.mode=adaptive",
        // Least squares back after 15 s of pole placement (its estimate of then is stale: it
        // restarts from θ*; kept, it passed 18 mm here).
        "27:feed_controller.controller=mrac",
        "30:feed_controller.controller=pole_placement",
    ];
    let duration_s = 33.0;
    let args = SimArgs {
        params_files: vec![precision_yaml()],
        at: changes.iter().map(|s| s.to_string()).collect(),
        reference_yaml: Some(sine(0.0)),
        duration_s: Some(duration_s),
        ..SimArgs::default()
    };
    let mut times: Vec<f64> = changes.iter().map(|c| c.split(':').next().unwrap().parse().unwrap()).collect();
    let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut trips = 0;
    for _ in 0..sim.steps_for(duration_s) {
        let r = sim.step();
        assert!(r.output.command_v.is_finite());
        samples.push((r.stamp_ns as f64 * 1e-9, r.output.tracking_error_m.abs() * 1e3));
        trips = r.output.mrac_guard_trips;
    }
    let peak = |from: f64, to: f64| samples.iter().filter(|s| s.0 >= from && s.0 < to).map(|s| s.1).fold(0.0, f64::max);
    times.push(duration_s);
    for (i, pair) in times.windows(2).enumerate() {
        let (ts, next) = (pair[0], pair[1]);
        let before = peak(ts - 1.0, ts);
        let after = peak(next - 1.0, next);
        let transient = peak(ts, next - 1.0);
        println!("{}: before {before:.4} mm, during the first 2 s {transient:.4} mm, settled {after:.4} mm", changes[i]);
        // The transient of a switch: at most 0.25 mm beyond the worse steady error (MRAC's own
        // lag, 4.087 mm, when it is involved; pole placement's ≈ 0.03 mm between its variants).
        assert!(transient <= before.max(after) + 0.25, "{}: {transient} mm against {before} / {after} mm", changes[i]);
    }
    assert_eq!(trips, 0, "the guard acted");
}

/// Where on the sine a switch to least squares falls: twelve switch times over a quarter period
/// each, from pole placement and from the gradient law. Least squares takes over with a fresh
/// P = R0⁻¹; in a few of these the first reversal after the switch still passes the guard's bound
/// once (known: 3 of 24 today), and every run settles to e0 ≤ 0.05 mm.
#[test]
fn switches_to_least_squares_at_any_point_of_the_sine_settle() {
    let mut guarded = Vec::new();
    for k in 0..12 {
        let dt = k as f64 * 0.125 / 6.0;
        for (label, at, end) in [
            ("PP → LS", vec![format!("{}:feed_controller.controller=mrac", 4.0 + dt)], 7.0),
            (
                "gradient → LS",
                vec![
                    "3:feed_controller.controller=mrac".to_string(),
                    "6:feed_controller.mrac.adaptation_law=gradient".to_string(),
                    format!("{}:feed_controller.mrac.adaptation_law=least_squares", 9.0 + dt),
                ],
                12.0,
            ),
        ] {
            let args = SimArgs {
                params_files: vec![precision_yaml()],
                at,
                reference_yaml: Some(sine(0.0)),
                duration_s: Some(end),
                ..SimArgs::default()
            };
            let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
            let (mut settled_mm, mut trips) = (0.0f64, 0);
            for _ in 0..sim.steps_for(end) {
                let r = sim.step();
                if r.stamp_ns as f64 * 1e-9 >= end - 2.0 {
                    settled_mm = settled_mm.max(r.output.model_error_m.abs() * 1e3);
                }
                trips = r.output.mrac_guard_trips;
            }
            println!("{label} at +{dt:.4} s: {trips} guard trips, e0 over the last 2 s {settled_mm:.4} mm");
            assert!(settled_mm <= 0.05, "{label} at +{dt} s: {settled_mm} mm");
            if trips > 0 {
                guarded.push((label, dt, trips));
            }
        }
    }
    assert!(guarded.len() <= 3, "{guarded:?}");
}

/// The reversal kick (`friction_compensation.reversal_kick`): with it no velocity reversal of the
/// sine sticks, at any friction level, sine phase (eighths of a sample) or command delay, and the
/// minute's RMS hardly moves with the delay's last µs; without it a third of them stick and the
/// RMS is a chaotic statistic (see `reversal_kick.rs`). Each run counts the periods the plant
/// ends stuck within 3 ms of a reversal of the reference (friction ×k as in the other tests:
/// the plant's, the compensation keeping its nominal settings).
#[test]
fn with_the_reversal_kick_no_reversal_sticks_and_the_error_is_steady() {
    let run = |extra: &[String], phase_rad: f64, delay_s: f64, duration_s: f64| -> (usize, f64) {
        let mut all = extra.to_vec();
        all.push(format!("feed_plant_sim.command_delay_s={delay_s}"));
        let args = SimArgs { params_files: vec![precision_yaml()], sets: all, reference_yaml: Some(sine(phase_rad)), duration_s: Some(duration_s), ..SimArgs::default() };
        let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
        let (mut stuck, mut sq, mut n) = (0, 0.0, 0usize);
        for _ in 0..sim.steps_for(duration_s) {
            let r = sim.step();
            let t = r.stamp_ns as f64 * 1e-9;
            if t >= 1.0 {
                // Within 3 ms of a reversal the sine moves slower than 7.9 m/s² · 3 ms.
                stuck += usize::from(r.plant_after.stuck && r.output.reference_velocity_m_s.abs() < 0.024);
                sq += r.output.tracking_error_m.powi(2);
                n += 1;
            }
        }
        (stuck, (sq / n as f64).sqrt())
    };
    let eighth = |k: u32| f64::from(k) * std::f64::consts::TAU * SINE_HZ * 1e-3 / 8.0;
    for level in [0.5, 1.0, 2.0] {
        let friction = friction_sets(level);
        for k in 0..8 {
            for delay_s in [0.0, 65e-6, 150e-6] {
                let (stuck, rms) = run(&friction, eighth(k), delay_s, 10.0);
                assert_eq!(stuck, 0, "friction ×{level}, phase {k}/8 sample, delay {delay_s} s: RMS {rms}");
                assert!(rms < 1.3e-6, "friction ×{level}, phase {k}/8, delay {delay_s} s: RMS {rms} m");
            }
        }
    }
    // Without the kick reversals stick, so this test can fail.
    let off = sets(&["feed_controller.friction_compensation.reversal_kick=0"], &friction_sets(1.0));
    let (stuck, rms) = run(&off, 0.0, 65e-6, 10.0);
    println!("friction ×1 without the kick: {stuck} stuck periods, RMS {:.2} µm", rms * 1e6);
    assert!(stuck > 10 && rms > 1.5e-6, "{stuck}, {rms} m");
    // Over a minute, delays 0.3 µs apart: the spread of the RMS a DDS loop is compared with.
    let rms: Vec<f64> = [64.4e-6, 64.7e-6, 65.0e-6, 65.3e-6, 65.6e-6].iter().map(|&d| run(&friction_sets(1.0), 0.0, d, 61.0).1).collect();
    let (lo, hi) = (rms.iter().cloned().fold(f64::INFINITY, f64::min), rms.iter().cloned().fold(0.0, f64::max));
    println!("60 s RMS at 64.4–65.6 µs: {:.3}–{:.3} µm", lo * 1e6, hi * 1e6);
    assert!(hi / lo < 1.05, "{rms:?}");
}
