//! The load-adaptive grip, provoked for real: a heavy, slippery cylinder (250 g, μ 0.45) on
//! the rapier simulation with the real controller. With the paper's fixed 1 N grip it slides
//! out of the fingers at the release; with the adaptive grip the controller senses the slip
//! (from the contacts and the pose it is given: no mass, no friction), raises the grip, and
//! the slip stops within the stabilisation phase.

use inhand_controller::Controller;
use inhand_frames::{FINGERS, GroundTruth, Phase};
use inhand_model::config::{ControllerConfig, InhandConfig};
use inhand_model::gravity::Gravity;
use inhand_model::hand::HandModel;
use inhand_model::object::{ObjectSpec, Shape};
use inhand_model::scenario::Scenario;
use inhand_model::task::Task;
use inhand_recorder::{EpisodeMetrics, Failure, Outcome, Summary};
use inhand_sim_rapier::Simulation;

fn heavy_slippery() -> ObjectSpec {
    ObjectSpec {
        name: "heavy-slippery".into(),
        shape: Shape::Cylinder { radius_m: 0.018, height_m: 0.1 },
        mass_kg: 0.25,
        friction: 0.45,
    }
}

/// Each cycle: the phase, the grip the controller planned with, the truth.
struct Trace {
    outcome: Outcome,
    cycles: Vec<(Phase, f64, GroundTruth)>,
}

fn episode(controller_config: ControllerConfig) -> Trace {
    episode_of(controller_config, &heavy_slippery(), Gravity::Axis)
}

fn episode_of(controller_config: ControllerConfig, object: &ObjectSpec, gravity: Gravity) -> Trace {
    let task = Task::TranslateY;
    let config = InhandConfig { controller: controller_config, ..InhandConfig::default() };
    let scenario = Scenario::new(object, task, &config.timing, gravity).expect("reachable");
    let mut sim = Simulation::new(&scenario, 1).expect("scene");
    let mut controller = Controller::new(HandModel::shadow(), config.controller.clone(), config.timing.clone(), task);
    let mut metrics = EpisodeMetrics::new(task, &config.timing);
    let mut cycles = Vec::new();
    while sim.phase() != Phase::Done {
        let (state, truth) = sim.observe();
        let command = controller.step(&state);
        let grip = command.planned_force_n.iter().sum::<f64>() / FINGERS as f64;
        cycles.push((sim.phase(), grip, truth));
        metrics.add(&truth, &command);
        sim.advance(&command);
    }
    Trace { outcome: metrics.outcome(), cycles }
}

fn height_m(truth: &GroundTruth) -> f64 {
    truth.object_pose_world.position_m[2]
}

#[test]
fn the_fixed_grip_loses_the_heavy_slippery_cylinder_the_adaptive_grip_stops_its_slip() {
    // The grip alone, both ways: the carried load's forces add to the planned mean, which is
    // the grip only with a zero-net plan.
    let adaptive = ControllerConfig { carry_load: false, ..InhandConfig::default().controller };
    let fixed = ControllerConfig { grip_rise_n_per_s: 0.0, ..adaptive.clone() };

    let lost = episode(fixed);
    assert_eq!(lost.outcome.failure, Some(Failure::ObjectLost), "{:?}", lost.outcome);
    assert!(lost.cycles.iter().all(|(_, grip, _)| (grip - adaptive.grip_force_n).abs() < 1e-9));

    let held = episode(adaptive.clone());
    assert!(held.outcome.success, "{:?}", held.outcome);
    let release = held.cycles.iter().position(|(p, _, _)| *p == Phase::Stabilise).expect("a release");
    let manipulate = held.cycles.iter().position(|(p, _, _)| *p == Phase::Manipulate).expect("manipulation");
    // The grip rises within 100 ms of the release, within its ceiling.
    let raised = held.cycles[release..].iter().position(|(_, grip, _)| *grip > adaptive.grip_force_n + 0.5);
    assert!(raised.is_some_and(|k| k < 100), "the grip rose {raised:?} cycles after the release");
    assert!(held.cycles.iter().all(|(_, grip, _)| *grip <= adaptive.grip_max_n + 1e-9));
    // The slip stops: the object sinks a few millimetres (4.1 measured), and by the end of the
    // stabilisation it is at rest along gravity.
    let start = height_m(&held.cycles[release].2);
    let sunk = held.cycles[release..manipulate].iter().map(|(_, _, t)| start - height_m(t)).fold(0.0, f64::max);
    assert!(sunk < 0.006, "sank {:.1} mm", sunk * 1e3);
    let speed = held.cycles[manipulate].2.object_linear_velocity_m_s[2].abs();
    assert!(speed < 0.005, "still sinking at {:.1} mm/s", speed * 1e3);
    // Where the fixed grip let it go, the object fell: more than the recorder's 2 cm.
    let fallen = height_m(&lost.cycles[release].2) - height_m(&lost.cycles.last().expect("cycles").2);
    assert!(fallen > 0.02, "fell {:.1} mm", fallen * 1e3);
}

/// A 250 g cylinder with the palm facing down: half of its weight along the contact normals.
/// The zero-net plan leaves that half to the position error, which the force integrals hold
/// against; the carried load leaves none.
#[test]
fn a_heavy_object_palm_down_ends_its_translation_on_target_only_with_the_load_carried() {
    let object = ObjectSpec {
        name: "heavy".into(),
        shape: Shape::Cylinder { radius_m: 0.018, height_m: 0.09 },
        mass_kg: 0.25,
        friction: 0.8,
    };
    let carried = InhandConfig::default().controller;
    let zero_net = ControllerConfig { carry_load: false, ..carried.clone() };
    let without = episode_of(zero_net, &object, Gravity::PalmDown).outcome;
    assert!(without.failure.is_none() && without.final_error_ratio > 0.2, "{without:?}");
    let with = episode_of(carried, &object, Gravity::PalmDown).outcome;
    assert!(with.success && with.final_error_ratio < 0.05, "{with:?}");
    // The hold's sag along the normals: below 0.05 of the translation's 5 mm with the load carried.
    let sag = with.hold_sag_m.expect("a hold").abs();
    assert!(sag < 0.05 * Task::TranslateY.scale(), "sagged {:.3} mm", sag * 1e3);
}

#[test]
fn gravity_reaches_the_simulator_process_and_the_summary() {
    use inhand_tests::{fresh_dir, inhand_run, short_config, summary_of};
    let out = fresh_dir("gravity-vector");
    let short = short_config();
    let summary = summary_of(&inhand_run(&["--gravity", "0,0.5,-5", "--config", short.to_str().unwrap()], &out));
    assert_eq!((summary.gravity.as_str(), summary.gravity_m_s2), ("0,0.5,-5", [0.0, 0.5, -5.0]));
    assert_eq!(summary.options.episode.settings.gravity, Gravity::Vector([0.0, 0.5, -5.0]));
    assert!(summary.outcome.success, "{summary:?}");
    let bad = inhand_run(&["--gravity", "down"], &out);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("palm-down"));
}

#[test]
fn the_object_benchmark_runs_the_same_objects_under_both_configurations() {
    use inhand_tests::{fresh_dir, inhand_short_json};
    let out = fresh_dir("bench-objects");
    // The comparison's file carries the short timing too, with the grip fixed and the plan's
    // net force zero.
    let fixed = out.join("fixed.toml");
    std::fs::write(
        &fixed,
        "[timing]\nstabilise_s = 0.1\nmotion_s = 0.3\nhold_s = 0.1\n[controller]\ngrip_rise_n_per_s = 0.0\ncarry_load = false\n",
    )
    .unwrap();
    let args = ["bench", "objects", "--n", "4", "--seed", "3", "--jobs", "2", "--compare", fixed.to_str().unwrap()];
    let report = inhand_short_json(&args, &out);
    let objects = report["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 4);
    assert_eq!(report["episodes"], 8);
    for (k, row) in objects.iter().enumerate() {
        let file = std::path::Path::new(row["file"].as_str().unwrap());
        let spec = ObjectSpec::from_toml_file(file).expect("a valid object file");
        assert_eq!(spec.mass_kg, row["mass_kg"].as_f64().unwrap());
        let summary = out.join("compare").join(format!("object-{k:03}")).join("summary.json");
        let summary = Summary::read(&summary).unwrap();
        assert_eq!(Some(summary.object.as_str()), row["file"].as_str());
        let grip = summary.outcome.max_grip_n;
        assert!((grip - 1.0).abs() < 1e-9, "the comparison's grip is fixed: {grip}");
        assert!(row["result"]["success"].is_boolean() && row["compare"]["success"].is_boolean());
    }
    for rates in [&report["rates"], &report["compare_rates"]] {
        let successes = objects
            .iter()
            .filter(|r| r[if rates == &report["rates"] { "result" } else { "compare" }]["success"] == true)
            .count();
        assert_eq!(rates["overall"]["successes"], successes);
        assert_eq!(rates["overall"]["runs"], 4);
    }
    assert!(out.join("objects.svg").is_file() && out.join("objects.json").is_file());
    assert!(out.join("objects-sag.svg").is_file());
    // The hold's sag per mass band, over the objects held through it.
    let held = objects.iter().filter(|r| r["result"]["hold_sag_m"].is_number()).count();
    let bands = report["rates"]["sag_by_mass_g"].as_array().unwrap();
    assert_eq!(bands.len(), 3);
    assert!(bands.iter().map(|b| b[1]["objects"].as_u64().unwrap()).sum::<u64>() <= held as u64);
    let _ = std::fs::remove_file(fixed);
}
