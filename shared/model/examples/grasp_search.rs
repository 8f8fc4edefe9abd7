//! Searches the grasp centre and grasp-axis tilt from which thumb and fingertips reach objects
//! of every preset thickness (how `GRASP_CENTRE_PALM` was chosen).
//! `cargo run --release -p inhand-model --example grasp_search`
use inhand_model::hand::{Finger, HandModel};
use nalgebra::{Point3, Vector3};
fn main() {
    let hand = HandModel::shadow();
    let seeds_th: Vec<[f64; 17]> = {
        let mut v = vec![];
        for a in [0.3, 0.7, 1.0] {
            for b in [0.4, 0.8, 1.1] {
                for c in [-0.3, 0.0, 0.3] {
                    let mut q = [0.0; 17];
                    q[0] = a;
                    q[1] = b;
                    q[3] = c;
                    q[4] = 0.3;
                    v.push(q);
                }
            }
        }
        v
    };
    let reach = |f: Finger, p: Point3<f64>| -> (f64, [f64; 17]) {
        let seeds: Vec<[f64; 17]> = if f == Finger::Thumb {
            seeds_th.clone()
        } else {
            [0.3, 0.8, 1.2]
                .iter()
                .flat_map(|&a| {
                    [0.2, 0.6, 1.0].iter().map(move |&b| {
                        let mut q = [0.0; 17];
                        let r = f.joint_range();
                        q[r.start + 1] = a;
                        q[r.start + 2] = b;
                        q[r.start + 3] = b;
                        q
                    })
                })
                .collect()
        };
        let mut best = (1.0, [0.0; 17]);
        for s in seeds {
            let (q, e) = hand.chain(f).solve_tip_position(&s, &p, 200);
            if e < best.0 {
                best = (e, q);
            }
            if e < 1e-5 {
                break;
            }
        }
        best
    };
    for alpha_deg in (0..=60).step_by(5) {
        let a = (alpha_deg as f64).to_radians();
        let yg = Vector3::new(0.0, a.cos(), a.sin());
        for cz in (60..=130).step_by(5) {
            for cy in (-90..=-20).step_by(5) {
                let c = Point3::new(0.0, cy as f64 / 1000.0, cz as f64 / 1000.0);
                let mut worst: f64 = 0.0;
                'h: for half in [0.024, 0.030, 0.035, 0.045] {
                    for f in Finger::ALL {
                        let x = match f {
                            Finger::Thumb => 0.015,
                            Finger::First => 0.030,
                            Finger::Middle => 0.011,
                            Finger::Ring => -0.008,
                        };
                        let sign = if f == Finger::Thumb { -1.0 } else { 1.0 };
                        let p = Point3::new(x, 0.0, 0.0) + (c.coords + yg * (sign * half));
                        let (e, _) = reach(f, p);
                        worst = worst.max(e);
                        if worst > 1e-3 {
                            break 'h;
                        }
                    }
                }
                if worst < 2e-4 {
                    println!("alpha {alpha_deg} cy {cy} cz {cz} worst {:.2}mm", worst * 1000.0);
                }
            }
        }
    }
}
