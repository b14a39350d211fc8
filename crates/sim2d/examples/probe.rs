//! Calibration probe: speed vs frequency and radius vs offset (development aid).
use shoal_sim2d::{FishParams, GaitShape, TravellingWave, measure::measure};

fn table(nu: f64) -> GaitShape {
    let a = GaitShape {
        amplitudes: [0.26, 0.44, 0.52],
        biases: [-1.33, -1.85],
    };
    let b = GaitShape::thesis_2p5hz();
    if nu <= 0.75 {
        a
    } else if nu <= 2.5 {
        let u = (nu - 0.75) / 1.75;
        let l = |x: f64, y: f64| x + (y - x) * u;
        GaitShape {
            amplitudes: std::array::from_fn(|i| l(a.amplitudes[i], b.amplitudes[i])),
            biases: std::array::from_fn(|i| l(a.biases[i], b.biases[i])),
        }
    } else {
        GaitShape {
            amplitudes: b.amplitudes.map(|r| r * 2.5 / nu),
            biases: b.biases,
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("swim");
    let mut p = FishParams::default();
    for kv in &args[2..] {
        let (k, v) = kv.split_once('=').unwrap();
        let v: f64 = v.parse().unwrap();
        match k {
            "tau" => p.servos.iter_mut().for_each(|s| s.time_constant = v),
            "pb" => p.servos.iter_mut().for_each(|s| s.proportional_band = v),
            "td" => p.servos.iter_mut().for_each(|s| s.derivative_time = v),
            "ctail" => p.hydro.c_tail = v,
            "cd" => p.hydro.cd_nose = v,
            "cf" => p.hydro.cf = v,
            "cnb" => p.hydro.cn_body = v,
            "cnf" => p.hydro.cn_fin = v,
            "cnp" => p.hydro.cn_pectoral = v,
            "ca" => p.hydro.ca_body = v,
            "caf" => p.hydro.ca_fin = v,
            "kappa" => p.hydro.added_mass_folded = v,
            "pa" => p.body.pectoral_area = v,
            _ => panic!("{k}"),
        }
    }
    let t0 = std::time::Instant::now();
    match mode {
        "swim" => {
            for nu in [0.5, 1.0, 1.5, 2.0, 2.25, 2.5, 2.75, 3.0] {
                let g: Box<dyn shoal_sim2d::Gait> = if std::env::var("CPG").is_ok() {
                    Box::new(shoal_sim2d::CpgGait::new().unwrap())
                } else {
                    Box::new(TravellingWave::new(table(nu)))
                };
                let dt = std::env::var("DT")
                    .map(|v| v.parse().unwrap())
                    .unwrap_or(1e-3);
                let m = measure(&p, g, nu, 0.0, 12.0, 6.0, dt).unwrap();
                println!("{nu:.2}:{:.1} {:.2?}", m.speed * 100.0, m.joint_amplitudes);
            }
            println!();
        }
        _ => {
            for x in [-1.0, -0.5, 0.25, 0.5, 0.75, 1.0] {
                let g: Box<dyn shoal_sim2d::Gait> = if std::env::var("CPG").is_ok() {
                    Box::new(shoal_sim2d::CpgGait::new().unwrap())
                } else {
                    Box::new(TravellingWave::new(table(1.0)))
                };
                let m = measure(&p, g, 1.0, x, 25.0, 10.0, 1e-3).unwrap();
                print!("{x:.2}:{:.1}({:.2}) ", m.radius * 100.0, m.yaw_rate);
            }
            println!();
        }
    }
    eprintln!("{:?}", t0.elapsed());
}
