//! A simulator log (written with the Foxglove SDK: `/obstacle` in protobuf,
//! the camera in JSON) replays through shoal-control's `McapReplay` with
//! every frame's fish and the obstacle's pose.

use std::io::Cursor;
use std::sync::Arc;
use std::time::Duration;

use shoal_control::poses::{McapReplay, PoseSource, ReplaySpeed};
use shoal_control::rt::ManualClock;
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{Quiet, Scenario, run};

#[test]
fn a_simulator_log_replays_with_its_fish_and_obstacle() {
    let cfg = ObstacleScenario {
        number: 1,
        fish: 3,
        tasks: 1,
        time_limit: 5.0,
        ..Default::default()
    };
    let mut s = Scenario::obstacle(cfg, 5);
    s.dt = 2e-3;
    let out = run(&s, &mut Quiet).unwrap();
    let bytes = shoal_sim2d::log::write_mcap(&out, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let clock = Arc::new(ManualClock::new());
    let mut replay =
        McapReplay::from_bytes(&bytes, ReplaySpeed::Recorded { factor: 1.0 }, clock).unwrap();
    assert!(replay.len() > 100, "{}", replay.len());
    let (mut frames, mut with_obstacle, mut first) = (0, 0, None);
    while let Some(f) = replay.next(Duration::from_secs(1)).unwrap() {
        frames += 1;
        assert_eq!(f.fish.len(), 3, "{f:?}");
        match f.obstacle {
            Some(o) => {
                with_obstacle += 1;
                first.get_or_insert(f.t_us);
                // In the divider's gap at x = 1.5 m, y = 1 m, or pushed a
                // little into the feeding area.
                assert!(
                    (1.4..1.8).contains(&o.x) && (o.y - 1.0).abs() < 0.2,
                    "{o:?}"
                );
            }
            // Only the camera frames before the first logged obstacle
            // pose lack it.
            None => assert!(
                first.is_none(),
                "frame at {} us without the obstacle",
                f.t_us
            ),
        }
    }
    assert_eq!(frames, replay.len());
    assert!(first.is_some_and(|t| t <= 200_000), "{first:?}");
    assert!(with_obstacle + 6 >= frames, "{with_obstacle} of {frames}");
}
