//! Every row of the README's results table, reproduced by feed_sim to the digits printed there
//! (r = 50 sin 4πt mm, 1 kHz, 20 s, peaks over the last 2 s). These are regression values of the
//! deterministic simulation: where the table has an independent derivation (4.83 mm = A·ω/Kv,
//! 3.46 mm = A·|1 − M(j4π)|) tests/paper.rs and feed_controller's tests check that too; the friction
//! rows have none (the paper gives no friction numbers), so this test is what backs them.

use feed_sim::{run, SimArgs, SimSetup};

struct Row {
    what: &'static str,
    sets: &'static [&'static str],
    /// Tracking error r − y, peak [mm], printed to 3 decimals.
    tracking_mm: f64,
    /// Model error y − ym, peak [mm] and its printed decimals; None for pole placement.
    model_mm: Option<(f64, i32)>,
    /// Last time the model error was ≥ 0.1 mm [s], printed to 2 decimals ("–" in the table: None).
    last_above_s: Option<f64>,
}

const NO_FRICTION: &[&str] = &["feed_plant_sim.friction.coulomb=0", "feed_plant_sim.friction.stribeck=0"];

const ROWS: &[Row] = &[
    Row { what: "PP, friction off", sets: NO_FRICTION, tracking_mm: 4.830, model_mm: None, last_above_s: None },
    Row { what: "PP, friction on", sets: &[], tracking_mm: 5.428, model_mm: None, last_above_s: None },
    Row {
        what: "MRAC paper θ(0) = 0, friction off",
        sets: &["feed_plant_sim.friction.coulomb=0", "feed_plant_sim.friction.stribeck=0", "feed_controller.controller=mrac", "feed_controller.mrac.structure=paper"],
        tracking_mm: 3.460,
        model_mm: Some((0.0006, 4)),
        last_above_s: Some(1.60),
    },
    Row {
        what: "MRAC paper θ(0) = 0, friction on",
        sets: &["feed_controller.controller=mrac", "feed_controller.mrac.structure=paper"],
        tracking_mm: 3.336,
        model_mm: Some((1.146, 3)),
        last_above_s: None,
    },
    Row {
        what: "MRAC rd3 θ(0) = 0, friction off",
        sets: &[
            "feed_plant_sim.friction.coulomb=0",
            "feed_plant_sim.friction.stribeck=0",
            "feed_controller.controller=mrac",
            "feed_controller.mrac.structure=relative_degree_3",
            "feed_controller.mrac.rd3.warm_start_from_model=false",
        ],
        tracking_mm: 4.087,
        model_mm: Some((0.0012, 4)),
        last_above_s: Some(2.73),
    },
    Row {
        what: "MRAC rd3 θ(0) = 0, friction on",
        sets: &["feed_controller.controller=mrac", "feed_controller.mrac.structure=relative_degree_3", "feed_controller.mrac.rd3.warm_start_from_model=false"],
        tracking_mm: 4.206,
        model_mm: Some((1.791, 3)),
        last_above_s: None,
    },
    Row {
        what: "MRAC rd3 θ* warm start, friction off",
        sets: &["feed_plant_sim.friction.coulomb=0", "feed_plant_sim.friction.stribeck=0", "feed_controller.controller=mrac", "feed_controller.mrac.structure=relative_degree_3"],
        tracking_mm: 4.087,
        model_mm: Some((0.0012, 4)),
        last_above_s: Some(0.0),
    },
];

/// `value` printed with `decimals` decimals reads `printed`.
fn prints_as(value: f64, printed: f64, decimals: i32) -> bool {
    (value - printed).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-12
}

#[test]
fn every_row_of_the_results_table_is_what_feed_sim_computes() {
    for row in ROWS {
        let args = SimArgs {
            sets: row.sets.iter().map(|s| s.to_string()).collect(),
            reference_yaml: Some("{waveform: sine, amplitude: 0.05, frequency: 2.0}".into()),
            duration_s: Some(20.0),
            ..SimArgs::default()
        };
        let s = run(&SimSetup::from_args(&args).unwrap(), |_| {}).unwrap().summary;
        let tracking_mm = s.metrics.tracking_error_m.peak_last_2s * 1e3;
        println!("{}: tracking {tracking_mm:.4} mm, model {:?}", row.what, s.metrics.model_error_m.as_ref().map(|m| (m.peak_last_2s * 1e3, m.last_above_1e_4_s)));
        assert!(prints_as(tracking_mm, row.tracking_mm, 3), "{}: tracking error {tracking_mm:.4} mm, table {}", row.what, row.tracking_mm);
        match (row.model_mm, &s.metrics.model_error_m) {
            (None, None) => {}
            (Some((printed, decimals)), Some(m)) => {
                let model_mm = m.peak_last_2s * 1e3;
                assert!(prints_as(model_mm, printed, decimals), "{}: model error {model_mm:.5} mm, table {printed}", row.what);
                match row.last_above_s {
                    Some(t) => assert!(prints_as(m.last_above_1e_4_s, t, 2), "{}: last ≥ 0.1 mm at {} s, table {t}", row.what, m.last_above_1e_4_s),
                    // "–": with friction the model error never settles below 0.1 mm.
                    None => assert!(m.last_above_1e_4_s > 19.0, "{}: last ≥ 0.1 mm at {} s, the table says it stays above", row.what, m.last_above_1e_4_s),
                }
            }
            (want, got) => panic!("{}: model error {want:?} in the table, {got:?} computed", row.what),
        }
    }
}
