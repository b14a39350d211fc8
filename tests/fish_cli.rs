//! The on-board controller against the `shoal cpg` command line: the same
//! gait commanded through the transition layer gives the same f64 joint
//! angles, bit for bit (the CLI prints shortest round-trip decimals).

use std::process::Command;

use shoal_fish::{FishConfig, FishController, SpeedTable};
use shoal_link::AckResult;

fn cli_angles(args: &[&str]) -> Vec<[f64; 3]> {
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["cpg", "linear"])
        .args(args)
        .output()
        .expect("run shoal cpg");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[1], v[2], v[3]]
        })
        .collect()
}

#[test]
fn fish_angles_equal_shoal_cpg_bit_for_bit() {
    for (nu, x) in [("1.5", "0.2"), ("2.5", "0"), ("0.75", "-0.6")] {
        let rows = cli_angles(&[
            "--freq",
            nu,
            "--direction",
            x,
            "--dt",
            "0.02",
            "--duration",
            "8",
        ]);
        assert_eq!(rows.len(), 401);
        let mut cfg = FishConfig::<f64>::new(1);
        cfg.host = 0;
        let mut fish = FishController::<f64>::new(cfg, SpeedTable::thesis()).unwrap();
        // Commanded before the first step, from the zero state, as the CLI.
        let r = fish.command_gait(nu.parse().unwrap(), x.parse().unwrap());
        assert_eq!(r, AckResult::Accepted);
        for (k, want) in rows.iter().enumerate().skip(1) {
            let got = fish.tick(k as u64 * 20_000, &[], &mut []).angles;
            for j in 0..3 {
                assert_eq!(
                    got[j].to_bits(),
                    want[j].to_bits(),
                    "nu {nu}, X {x}, step {k}, joint {j}"
                );
            }
        }
    }
}
