//! Golden outputs pinned bit for bit before the performance work of issue 16
//! (simulator targets): the final pose, joint angles, servo targets and CPG
//! phases of every fish (`f64::to_bits`), key summary numbers, and an FNV-1a
//! digest of the whole run output (every frame, camera observation, event,
//! task record and transmitted packet). An optimisation that changes any
//! bit of a run fails here.
//!
//! `GOLDEN_PRINT=1 cargo test -p shoal-sim2d --test golden_perf -- --nocapture`
//! prints the current values in the form of the tables below.

use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{
    FishParams, FormationScenario, Kind, Pilot, Pose2, Quiet, RunOutput, Scenario, TankParams,
    World, default_speed_table, run,
};

/// FNV-1a, 64 bit.
fn fnv(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Digest of the whole output: its JSON (floats in shortest round-trip
/// form, so bit-exact) and the transmitted packets.
fn digest(out: &RunOutput) -> u64 {
    let mut text = serde_json::to_string(out).expect("json");
    text.push_str(&format!("{:?}", out.link_tx));
    fnv(text.as_bytes())
}

/// The pinned bits of a run: per fish (x, y, heading, joints, targets,
/// phases) of the last frame, then summary numbers.
fn bits(out: &RunOutput) -> Vec<u64> {
    let mut v = Vec::new();
    let last = out.frames.last().expect("frames");
    v.push(last.t.to_bits());
    for f in &last.fish {
        v.extend([f.pose.x, f.pose.y, f.pose.heading].map(f64::to_bits));
        v.extend([f.com[0], f.com[1]].map(f64::to_bits));
        v.extend(f.joints.map(f64::to_bits));
        v.extend(f.targets.map(f64::to_bits));
        v.extend(f.phases.map(f64::to_bits));
    }
    if let Some(o) = last.obstacle {
        v.extend([o.x, o.y, o.heading].map(f64::to_bits));
    }
    let s = &out.summary;
    v.push(s.sim_time_s.to_bits());
    v.push(s.steps);
    for x in [
        s.speed_cm_s,
        s.camera_speed_cm_s,
        s.yaw_rate_rad_s,
        s.mean_n_c,
        s.mean_task_time_s,
        s.success_rate,
    ]
    .into_iter()
    .flatten()
    {
        v.push(x.to_bits());
    }
    if let Some(p) = &s.personalities {
        v.extend(p.iter().map(|x| x.to_bits()));
    }
    if let Some(l) = &s.link {
        v.extend([l.commands_sent, l.host_frames, l.fish_frames, l.bytes_sent]);
        v.push(l.utilization.to_bits());
    }
    if let Some(f) = &s.formation {
        let j = serde_json::to_string(f).expect("json");
        v.push(fnv(j.as_bytes()));
    }
    v.push(out.frames.len() as u64);
    v.push(out.camera.len() as u64);
    v.push(out.events.len() as u64);
    v
}

fn check(name: &str, out: &RunOutput, want_bits: &[u64], want_digest: u64) {
    let (b, d) = (bits(out), digest(out));
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!(
            "// {name}\nconst {name}_BITS: &[u64] = &{b:#x?};\nconst {name}_DIGEST: u64 = {d:#x};"
        );
        return;
    }
    assert_eq!(b, want_bits, "{name}: pinned bits changed");
    assert_eq!(d, want_digest, "{name}: output digest changed");
}

#[test]
fn golden_swim_one_fish_2s() {
    let s = Scenario::single(Kind::Swim, 2.5, 0.0, 2.0);
    let out = run(&s, &mut Quiet).expect("swim");
    check("SWIM", &out, SWIM_BITS, SWIM_DIGEST);
}

#[test]
fn golden_turn_one_fish_in_tank() {
    let mut s = Scenario::single(Kind::Turn, 2.0, 0.3, 3.0);
    s.tank = Some(TankParams::default());
    let out = run(&s, &mut Quiet).expect("turn");
    check("TURN", &out, TURN_BITS, TURN_DIGEST);
}

#[test]
fn golden_obstacle_5_fish_1_task() {
    let cfg = ObstacleScenario {
        fish: 5,
        tasks: 1,
        ..Default::default()
    };
    let out = run(&Scenario::obstacle(cfg, 1), &mut Quiet).expect("obstacle");
    check("OBSTACLE5", &out, OBSTACLE5_BITS, OBSTACLE5_DIGEST);
}

#[test]
fn golden_obstacle_14_fish_1_task() {
    let cfg = ObstacleScenario {
        fish: 14,
        tasks: 1,
        ..Default::default()
    };
    let out = run(&Scenario::obstacle(cfg, 3), &mut Quiet).expect("obstacle");
    check("OBSTACLE14", &out, OBSTACLE14_BITS, OBSTACLE14_DIGEST);
}

#[test]
fn golden_formation_5s() {
    let s = Scenario::formation(FormationScenario::default(), 5.0, 1);
    let out = run(&s, &mut Quiet).expect("formation");
    check("FORMATION", &out, FORMATION_BITS, FORMATION_DIGEST);
}

/// The bench's world (benches/sim2d.rs): 7 fish driven by on-board pilots,
/// stepped directly (no radio, no camera).
#[test]
fn golden_world_7_fish_pilots() {
    let dt = 1e-3;
    let mut w = World::new(dt).unwrap();
    w.add_tank(&TankParams::default()).unwrap();
    let mut pilots = Vec::new();
    for i in 0..7 {
        let pose = Pose2 {
            x: 0.6 + 0.2 * (i % 2) as f64,
            y: 0.2 + 0.26 * i as f64,
            heading: 0.1 * i as f64,
        };
        w.add_fish(FishParams::default(), pose).unwrap();
        let mut p = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
        p.command(1.5, 0.3).unwrap();
        pilots.push(p);
    }
    for _ in 0..3000 {
        for (i, p) in pilots.iter_mut().enumerate() {
            w.set_targets(i, p.tick()).unwrap();
        }
        w.step().unwrap();
    }
    let mut b = vec![w.time().to_bits(), w.steps()];
    for i in 0..7 {
        let (p, v) = w.fish_pose(i).unwrap();
        b.extend([p.x, p.y, p.heading, v[0], v[1]].map(f64::to_bits));
        let f = &w.fish()[i];
        b.extend(f.angles().map(f64::to_bits));
        b.extend(f.torques().map(f64::to_bits));
        b.extend(w.fish_com(i).unwrap().map(f64::to_bits));
        for q in w.fish_outline(i).unwrap() {
            b.extend(q.map(f64::to_bits));
        }
    }
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!("// WORLD7\nconst WORLD7_BITS: &[u64] = &{b:#x?};");
        return;
    }
    assert_eq!(b, WORLD7_BITS, "world: pinned bits changed");
}

// The values printed by the code before the optimisations (GOLDEN_PRINT=1).
const SWIM_BITS: &[u64] = &[
    0x3ffffffffffffe13,
    0x3fdf247020000000,
    0x3f73cb9560000000,
    0x3fb561b820000000,
    0x3fe02ecf0c3f35ba,
    0x3f7b532cef684bda,
    0x3ee7800000000000,
    0xbf96327680000000,
    0xbf9ebbfc80000000,
    0x3fc5da6ecbc45cf6,
    0x3fc5dfc21a3aaf26,
    0x3fc33d00ab39206e,
    0x403f35e4d1c2f305,
    0x403f35e4d1c2f305,
    0x403ee1e46373373a,
    0x3ffffffffffffe13,
    0x7d0,
    0x404133d7d76ada1f,
    0x404065c687441892,
    0x3f873996000002d0,
    0x1,
    0x3,
    0x3,
    0x59,
    0x3f6fa504ede1ad7b,
    0x33,
    0x33,
    0x1,
];
const SWIM_DIGEST: u64 = 0x31bc732b70ea8af;
const TURN_BITS: &[u64] = &[
    0x4007fffffffffe12,
    0x3ff2e86940000000,
    0x3fe10a3480000000,
    0xbffb427900000000,
    0x3ff2a132af032916,
    0x3fe05bab32f684be,
    0x3fd6eb3200000000,
    0x3fd6864140000000,
    0x3faf278600000000,
    0x3fdddffb01034d10,
    0x3fddd14428514d4f,
    0x3fc5598f9ba033dc,
    0x4042b32a345f5a13,
    0x4042b0fddf17ee16,
    0x4042b32a345f5a13,
    0x4007fffffffffe12,
    0xbb8,
    0x403bc217bea5f12b,
    0x403c14ae16944b22,
    0xbfe0fba0c000020e,
    0x1,
    0x4,
    0x4,
    0x77,
    0x3f6c35221ddf3873,
    0x4c,
    0x4c,
    0x2,
];
const TURN_DIGEST: u64 = 0xd290490c91b47f2b;
const OBSTACLE5_BITS: &[u64] = &[
    0x403b47ae147aecab,
    0x3ff76aa100000000,
    0x3fe71e9360000000,
    0x3fc4481160000000,
    0x3ff7c4a081f9add3,
    0x3fe7c519e0000000,
    0xbfdbe139b0000000,
    0xbfdb7307a0000000,
    0x3fb5a12b00000000,
    0x3fcb28a15bf1320c,
    0x3fcb2d7add59f9e8,
    0x3fc61e702804f9ff,
    0x407abba0a4dc5e39,
    0x407abba0a4dc5e39,
    0x407ab6609df7627c,
    0x3fe3d615e0000000,
    0x3fe76e08c0000000,
    0x0,
    0x3fe4735a02f684be,
    0x3fe76e08bfffffff,
    0x0,
    0x0,
    0x0,
    0x0,
    0x0,
    0x0,
    0x40555b8dde93bbe8,
    0x40555b8dde93bbe8,
    0x40555b8dde93bbe8,
    0x3fe56c0f80000000,
    0x3ff0017840000000,
    0x0,
    0x3fe60953a1948b11,
    0x3ff0017840000000,
    0x0,
    0x0,
    0x0,
    0x0,
    0x0,
    0x0,
    0x40555b8dde93bbe8,
    0x40555b8dde93bbe8,
    0x40555b8dde93bbe8,
    0x3fe4ad7820000000,
    0x3ff49673e0000000,
    0x0,
    0x3fe54abc42f684bc,
    0x3ff49673e0000000,
    0x0,
    0x0,
    0x0,
    0x0,
    0x0,
    0x0,
    0x40555b8dde93bbe8,
    0x40555b8dde93bbe8,
    0x40555b8dde93bbe8,
    0x3ff6fe2e20000000,
    0x3ff2b5dca0000000,
    0x3fcabcace0000000,
    0x3ff749e437b425ec,
    0x3ff2ed6ce0ca4588,
    0xbfce30ff3c000000,
    0xbfce52bbc4000000,
    0x3fb6015040000000,
    0x3fd479d8de5b9934,
    0x3fd47c4a0173e9f4,
    0x3fc629490649b52c,
    0x407abb66e7ddca54,
    0x407abb66e7ddca54,
    0x407ab626e0f8ce97,
    0x3ffa677c20000000,
    0x3ff023c6e0000000,
    0x3faab8fb60000000,
    0x403b47ae147aecab,
    0x6a90,
    0x4000000000000000,
    0x403b476c8b439581,
    0x3ff0000000000000,
    0x3fee666666666666,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x54f,
    0x569,
    0x5d9,
    0xa37d,
    0x3fc10bf8b50b89c5,
    0x89,
    0xd57,
    0x8,
];
const OBSTACLE5_DIGEST: u64 = 0xb9269b0d65713cf6;
const OBSTACLE14_BITS: &[u64] = &[
    0x40126666666665d5,
    0x3ff3861aa0000000,
    0x3fdf8e71c0000000,
    0x3ff46fb200000000,
    0x3ff3d5ae59add3c1,
    0x3fe05a6391c71c71,
    0x3fd507c300000000,
    0x3fd48cfd80000000,
    0x3fb621fe00000000,
    0x3fce8fdc4b324aa8,
    0x3fce8c9816bc8ff6,
    0xbfabc5768f626b2f,
    0x4051d51d7f8c3cb1,
    0x4051d51d7f8c3cb1,
    0x4051c01d63f84dbe,
    0x3ff730db40000000,
    0x3fe2342560000000,
    0xbfc0bc1ec0000000,
    0x3ff77e0781948b10,
    0x3fe20cc77ed097b4,
    0x3faaccd980000000,
    0x3fa138dc20000000,
    0x3fb80206b0000000,
    0xbfbf67e50a21cddc,
    0xbfbf6e4e44fb0176,
    0xbfaa95e4de7a8475,
    0x4051d4394ef01a4d,
    0x4051d4394ef01a4d,
    0x4051bf39335c2b5a,
    0x3feac35fe0000000,
    0x3fdd77d5a0000000,
    0xbfc12d6140000000,
    0x3feb5f3a425ed097,
    0x3fdd4dc36dd3c0ca,
    0xbeeeb00000000000,
    0xbef4d00000000000,
    0xbeeed80000000000,
    0x0,
    0x0,
    0x0,
    0x402c5bc1c2587448,
    0x402c5bc1c2587448,
    0x402c5bc1c2587448,
    0x3ff7013ea0000000,
    0x3fe4ea1520000000,
    0xbfc3cbee80000000,
    0x3ff74e3209161f9b,
    0x3fe4c4ac5ba78195,
    0x3f9f74dc80000000,
    0x3fa0fd3f80000000,
    0x3fbc836ed0000000,
    0xbfd2311fe7ba603a,
    0xbfd232b258d8c18b,
    0xbfa96559fb5b921a,
    0x4051d35560a05042,
    0x4051d35560a05042,
    0x4051be55450c614f,
    0x3ff5fa03e0000000,
    0x3fe9bfff00000000,
    0x3fa0396d80000000,
    0x3ff648b84c3f35ba,
    0x3fe9d624bc0ca458,
    0xbfa9547060000000,
    0xbfb59e8ce0000000,
    0x3fb589d4a4000000,
    0x3fd17e51b4ef2e79,
    0x3fd17ccf3380e28e,
    0xbfa70195484ee5f2,
    0x4051d18e47d3b947,
    0x4051d18e47d3b947,
    0x4051bc8e2c3fca54,
    0x3ff729f8e0000000,
    0x3fedc11a20000000,
    0xbfae996120000000,
    0x3ff77bbca38e38e5,
    0x3fed748e5c0ca458,
    0x3fc8215e58000000,
    0x3fc7a1fba0000000,
    0x3fb6728580000000,
    0x3fce1147e888c21f,
    0x3fce0e5308222c87,
    0xbfa5ce79afbdc8f3,
    0x4051d0ab1bd39841,
    0x4051d0ab1bd39841,
    0x4051bbab003fa94e,
    0x3ff711cb00000000,
    0x3ff0eed640000000,
    0xbfaa4aede0000000,
    0x3ff76339a4bda12f,
    0x3ff0cc0124587e6b,
    0x3fc5ad1b50000000,
    0x3fc6599bb0000000,
    0x3fb68e4e00000000,
    0x3fd0a9d0397bf97a,
    0x3fd0a85deadcbf79,
    0xbfa49aa15312be6b,
    0x4051cfc82f1919d9,
    0x4051cfc82f1919d9,
    0x4051bac813852ae6,
    0x3fde3a46e0000000,
    0x3ff004fd80000000,
    0x3fe4b64b80000000,
    0x3fdf3534e7e6b74e,
    0x3ff03466a684bda1,
    0x3ef7700000000000,
    0x3f09280000000000,
    0x3f0eb80000000000,
    0x0,
    0x0,
    0x0,
    0x402c5bc1c2587448,
    0x402c5bc1c2587448,
    0x402c5bc1c2587448,
    0x3fe3763e80000000,
    0x3ff2abb660000000,
    0xbfe0016000000000,
    0x3fe4003ec587e6b7,
    0x3ff286007d3c0ca5,
    0x3ec4800000000000,
    0xbeb8000000000000,
    0xbedb400000000000,
    0x0,
    0x0,
    0x0,
    0x402c5bc1c2587448,
    0x402c5bc1c2587448,
    0x402c5bc1c2587448,
    0x3ff5e2ddc0000000,
    0x3ff21d4ba0000000,
    0xbfbc694040000000,
    0x3ff636881161f9ae,
    0x3ff1e47c7cd6e9e0,
    0x3fd1ab40c8000000,
    0x3fd16c9b60000000,
    0x3fb8909700000000,
    0x3fcdaa5ec0ce04ee,
    0x3fcda79b087fe3d9,
    0xbfa230f63389469f,
    0x4051ce031086da23,
    0x4051ce031086da23,
    0x4051b902f4f2eb30,
    0x3ff6f578a0000000,
    0x3ff39b7220000000,
    0xbfb8985d20000000,
    0x3ff744e6a2c3f35c,
    0x3ff3770a66b74f03,
    0x3fc4821190000000,
    0x3fc4869070000000,
    0x3fba4c0540000000,
    0x3fb60d8f6838351a,
    0x3fb6082937b580d0,
    0xbfa0fb4143218ba7,
    0x4051cd20dd3d72c3,
    0x4051cd20dd3d72c3,
    0x4051b820c1a983d0,
    0x3ff705d6c0000000,
    0x3ff53dbc40000000,
    0xbfc4dfab40000000,
    0x3ff7603f7f9add3c,
    0x3ff4e9b28c3f35b9,
    0x3fdae88c80000000,
    0x3fdb232fc0000000,
    0x3fbc238200000000,
    0x3fd0eb934a22743c,
    0x3fd0ea421ca5d5bd,
    0xbf9f8a1665e74359,
    0x4051cc3ee65654f3,
    0x4051cc3ee65654f3,
    0x4051b73ecac26600,
    0x3ff372bb40000000,
    0x3ff6ca05e0000000,
    0xbff7dd5580000000,
    0x3ff34307929161f9,
    0x3ff6681fa1948b0e,
    0x3fd5109080000000,
    0x3fd4f15d00000000,
    0x3fbb809800000000,
    0x3fc371e7c68bd4de,
    0x3fc36f5645382cfe,
    0xbf9d1cc594965f31,
    0x4051cb5d2b1e0015,
    0x4051cb5d2b1e0015,
    0x4051b65d0f8a1122,
    0x3ff72bf2a0000000,
    0x3ff68d0200000000,
    0xbfd3601020000000,
    0x3ff7726075ba7819,
    0x3ff64e4ff22c3f35,
    0x3fcc6b0520000000,
    0x3fcc3cab20000000,
    0x3fbdd04900000000,
    0xbf8498fb2de9b3c8,
    0xbf84bff2f46425d0,
    0xbf983feb8bbdf7e9,
    0x4051c99a64f6147b,
    0x4051c99a64f6147b,
    0x4051b49a49622588,
    0x3ffa6c4a60000000,
    0x3fefd75bc0000000,
    0x3f860cee00000000,
    0x40126666666665d5,
    0x11f8,
    0x4026000000000000,
    0x401265604189374c,
    0x3ff0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fe0000000000000,
    0x3fee666666666666,
    0x4f6,
    0x4f0,
    0x531,
    0x92cc,
    0x3fe6b17f9370c366,
    0x18,
    0x658,
    0x11,
];
const OBSTACLE14_DIGEST: u64 = 0xd25cbd7f4d7286fb;
const FORMATION_BITS: &[u64] = &[
    0x4014000000000005,
    0x4000c72560000000,
    0x3ff4025940000000,
    0x3fc9f81ba0000000,
    0x4000ecea7b74f032,
    0x3ff432c8871c71c6,
    0xbfc6eab4b8000000,
    0xbfc6b5a668000000,
    0xbfc56c5c20000000,
    0xbfc6e1e1dc76b584,
    0xbfc6ebf406eed4f9,
    0xbfc653426eb73814,
    0x404150936ae619f5,
    0x40414c92f3abf04a,
    0x40414c92f3abf04a,
    0x40008988c0000000,
    0x3fe7e302a0000000,
    0xbfcc1d5ce0000000,
    0x4000aef584bda12f,
    0x3fe77d59a97b425f,
    0x3fc79f2190000000,
    0x3fc7c74eb0000000,
    0x3fc65a6600000000,
    0x3fc6d5f89c71eaf0,
    0x3fc6b539964b7b46,
    0x3fc5f72d478a13df,
    0x403f90d4dce49d95,
    0x403f99a58bea9f64,
    0x403f99a58bea9f64,
    0x3ff8e2e180000000,
    0x3ff811bfe0000000,
    0x3fcaa84d40000000,
    0x3ff92d78c587e6b6,
    0x3ff837d12781948a,
    0xbfc089d9d0000000,
    0xbfb9e6e700000000,
    0xbfba1a62c0000000,
    0xbfb3d87ba1db017e,
    0xbfa5fc1971a821bb,
    0xbfa54d7cb920cf32,
    0x4041d69c66303ced,
    0x4041f19e6c95a092,
    0x4041f19e6c95a092,
    0x3ff93f41c0000000,
    0x3fefcabe60000000,
    0xbfd015b040000000,
    0x3ff9886355ba781a,
    0x3fef627aca4587e6,
    0x3fc6fc2ec0000000,
    0x3fc6cd8560000000,
    0x3fc67ad960000000,
    0x3fc346ae7c360a15,
    0x3fc29cf4faaf7c3a,
    0x3fc2f320e6d17e33,
    0x403fea6052192c90,
    0x403ff96e0641da88,
    0x403ff96e0641da88,
    0x3ffa502820000000,
    0x3fdfd85000000000,
    0x3fcb42ba40000000,
    0x3ffa9b5274f03291,
    0x3fe0514f2a4587e6,
    0xbfc816ed58000000,
    0xbfc76aa1c8000000,
    0xbfc57d9a80000000,
    0xbfc71f3c10de3ac9,
    0xbfc76f100bbdcf57,
    0xbfc65095471d6da3,
    0x40415dbf43633a51,
    0x40414de1aab370ba,
    0x40414de1aab370ba,
    0x3ff1bb3b20000000,
    0x3ff3fc2f80000000,
    0xbfcf60a440000000,
    0x3ff204f76b425ed1,
    0x3ff3c4f0e9161f9b,
    0x3fc98e81d0000000,
    0x3fc9940710000000,
    0x3fc6b3c7a0000000,
    0x3fc63fa1f777e55b,
    0x3fc7954f53765342,
    0x3fc594926b66d60a,
    0x404311664c90330b,
    0x4042fb0ab9890d0e,
    0x4042fb0ab9890d0e,
    0x3ff2033c60000000,
    0x3fe7fc8a20000000,
    0x3fcb768e00000000,
    0x3ff24e60422c3f36,
    0x3fe862de9f9add3d,
    0xbfc86cf0d0000000,
    0xbfc7c676f0000000,
    0xbfc5c6c020000000,
    0xbfc6cccf025639f7,
    0xbfc7651feec45585,
    0xbfc640d86cccd228,
    0x4041672630b62f60,
    0x404152e22d8d06ad,
    0x404152e22d8d06ad,
    0x4014000000000005,
    0x1388,
    0x40302f03ea1b76c2,
    0x40303bb398752ff5,
    0x370,
    0x324,
    0x3ec,
    0x6627,
    0x3fdd0e8b74daf6bf,
    0xe2ab2624dd5af4b8,
    0x7e,
    0x372,
    0x2,
];
const FORMATION_DIGEST: u64 = 0xaad8eaf1878ce859;
const WORLD7_BITS: &[u64] = &[
    0x4007fffffffffe12,
    0xbb8,
    0x3fee4f8dc0000000,
    0x3fc4fc7440000000,
    0xbfe18ce980000000,
    0x3fc0b8a0e0000000,
    0x3fae02b160000000,
    0x3fc7811b00000000,
    0x3fc7c3e800000000,
    0xbfbcfad280000000,
    0x3fb126d86db7c85c,
    0x3fafe12582cc3836,
    0x3fb075b8fc8614b8,
    0x3feebd95cd6e9e07,
    0x3fc2d72a3c0ca458,
    0x3ff1570460000000,
    0x3fb49dfce0000000,
    0x3fee4f8dc0000000,
    0x3fc4fc7440000000,
    0x3fec849e40000000,
    0x3fc7bc6320000000,
    0x3feaa13400000000,
    0x3fc91ff580000000,
    0x3fe9b62800000000,
    0x3fca3f0940000000,
    0x3fe6f503c0000000,
    0x3fcd9c4480000000,
    0x3ff2b791a0000000,
    0x3fc65e3fc0000000,
    0xbff4be3ec0000000,
    0x3fc3dc4260000000,
    0xbfcc4edc80000000,
    0x3fc8530c00000000,
    0x3fc8b06880000000,
    0xbfbb8fef00000000,
    0x3fab68e2fc0717fb,
    0x3fa85d54b5b7cd16,
    0x3faa38f806e89eda,
    0x3ff2b02d6781948b,
    0x3fc39b2fcf684bda,
    0x3ff3691ea0000000,
    0x3f953b8f00000000,
    0x3ff2b791a0000000,
    0x3fc65e3fc0000000,
    0x3ff249cdc0000000,
    0x3fcd3d5540000000,
    0x3ff1b432a0000000,
    0x3fd1aa9300000000,
    0x3ff1747180000000,
    0x3fd34ec300000000,
    0x3ff0b52de0000000,
    0x3fd83b5300000000,
    0x3fef08ba20000000,
    0x3fdbd2f420000000,
    0xbff4be3e60000000,
    0x3fc3dc4340000000,
    0xbfcc4edb00000000,
    0x3fc8530b00000000,
    0x3fc8b06900000000,
    0xbfbb8fee00000000,
    0x3fab68eeddf6ec87,
    0x3fa85d4bc0f8b400,
    0x3faa38f25ea5d30a,
    0x3feef9f1bf35ba77,
    0x3fda716c3684bda0,
    0x3ff035ea20000000,
    0x3fd1f78d40000000,
    0x3fef08ba20000000,
    0x3fdbd2f420000000,
    0x3fee2d3260000000,
    0x3fdf427ee0000000,
    0x3fed01fc00000000,
    0x3fe12733a0000000,
    0x3fec8279a0000000,
    0x3fe1f94ba0000000,
    0x3feb03f280000000,
    0x3fe46f93a0000000,
    0x3ff2b791c0000000,
    0x3fe63b6440000000,
    0xbff4be3ea0000000,
    0x3fc3dc42a0000000,
    0xbfcc4eddc0000000,
    0x3fc8530b00000000,
    0x3fc8b06980000000,
    0xbfbb8fef00000000,
    0x3fab68f034fa1dc4,
    0x3fa85d477cc4c74d,
    0x3faa38f806e89eda,
    0x3ff2b02d8781948a,
    0x3fe58aa03f9add3c,
    0x3ff3691ec0000000,
    0x3fe14db0c0000000,
    0x3ff2b791c0000000,
    0x3fe63b6440000000,
    0x3ff249cde0000000,
    0x3fe7f329a0000000,
    0x3ff1b432c0000000,
    0x3fe9791dc0000000,
    0x3ff17471a0000000,
    0x3fea4b35c0000000,
    0x3ff0b52e00000000,
    0x3fecc17dc0000000,
    0x3fef08b9a0000000,
    0x3fee8d58e0000000,
    0xbff4be3de0000000,
    0x3fc3dc4400000000,
    0xbfcc4edc60000000,
    0x3fc8530c00000000,
    0x3fc8b06880000000,
    0xbfbb8fed00000000,
    0x3fab68e2fc0717fb,
    0x3fa85d535eb49bd6,
    0x3faa38ea501edc46,
    0x3feef9f13add3c0d,
    0x3feddc94de06522c,
    0x3ff035ea00000000,
    0x3fe99fa580000000,
    0x3fef08b9a0000000,
    0x3fee8d58e0000000,
    0x3fee2d31e0000000,
    0x3ff0228f20000000,
    0x3fed01fb80000000,
    0x3ff0e58940000000,
    0x3fec827920000000,
    0x3ff14e9540000000,
    0x3feb03f1e0000000,
    0x3ff289b940000000,
    0x3ff2b79120000000,
    0x3ff36fa2c0000000,
    0xbff4be3e20000000,
    0x3fc3dc42c0000000,
    0xbfcc4edbc0000000,
    0x3fc8530c00000000,
    0x3fc8b06880000000,
    0xbfbb8fed00000000,
    0x3fab68e250857f5c,
    0x3fa85d560cbafe58,
    0x3faa38ebe9a1a394,
    0x3ff2b02ce781948b,
    0x3ff31740be06522c,
    0x3ff3691e40000000,
    0x3ff0f8c900000000,
    0x3ff2b79120000000,
    0x3ff36fa2c0000000,
    0x3ff249cd40000000,
    0x3ff44b8560000000,
    0x3ff1b43220000000,
    0x3ff50e7f80000000,
    0x3ff17470e0000000,
    0x3ff5778b80000000,
    0x3ff0b52d60000000,
    0x3ff6b2af80000000,
    0x3fef08b960000000,
    0x3ff7989820000000,
    0xbff4be3e00000000,
    0x3fc3dc4440000000,
    0xbfcc4eddc0000000,
    0x3fc8530c00000000,
    0x3fc8b06880000000,
    0xbfbb8fef00000000,
    0x3fab68e5aa0d7a7d,
    0x3fa85d50b0ae3956,
    0x3faa38f8d3aa0280,
    0x3feef9f0ff35ba77,
    0x3ff740361b425ed1,
    0x3ff035e9e0000000,
    0x3ff521be60000000,
    0x3fef08b960000000,
    0x3ff7989820000000,
    0x3fee2d31a0000000,
    0x3ff8747ac0000000,
    0x3fed01fb40000000,
    0x3ff93774c0000000,
    0x3fec8278e0000000,
    0x3ff9a080c0000000,
    0x3feb03f1c0000000,
    0x3ffadba4c0000000,
];
