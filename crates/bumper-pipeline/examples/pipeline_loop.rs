//! The whole collision event pipeline inside a control loop: one `Pipeline::step` per tick,
//! start notifications and finished collision events — allocation-free after construction.
//! Runs over an embedded demo log as a stand-in for the robot:
//! `cargo run --release -p bumper-pipeline --example pipeline_loop`.

use bumper_dynamics::{Model, RootJoint};
use bumper_io::config::ConfigFile;
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::pipeline::{Pipeline, TickInput, TickStatus};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Once, at start-up: the model, the configuration (the thesis's for the bundled robot; for
    // another robot `bumper config init --urdf R` proposes one), the pipeline.
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating)?;
    let file = ConfigFile::default_for(&model).ok_or("not the bundled robot")?;
    let cfg = file.to_pipeline(&model, "(default)")?;
    let mut pipe = Pipeline::new(&cfg, &model)?;
    // The robot's state stream (here: a recorded log without a mode column: the mode rule decides).
    let mut log = DEMO_LOGS[1].reader(&model)?;
    let mut s = log.new_sample(&model);
    let mut warmed = false;
    while log.next_into(&mut s)? {
        // Every tick: q (nq), v (nv), Sᵀτ_m (nv), q̇_des (nv), foot contacts.
        let input = TickInput {
            t: s.t,
            q: &s.q,
            v: &s.v,
            tau: &s.tau,
            vdes: &s.vdes,
            contact: &s.contact,
            mode: None,
            ft: None,
            // Lost ticks show in `t`: the pipeline bridges up to 50 ms of them and re-anchors
            // after longer gaps. `gap: true` forces the re-anchoring (a restarted stream).
            gap: false,
        };
        if !warmed {
            // Once, on the state at start-up, before a deadline watchdog is armed: the first
            // tick then does not pay for the code's first run (it allocates; nothing changes).
            pipe.warm_up(&input);
            warmed = true;
        }
        let out = pipe.step(&input);
        // out[h]: per hypothesis (arm, base) F_ext, F', threshold, detector phase, ε, F_dis, F_c.
        let _eps_arm = out[0].detection.epsilon;
        // Whether the bumper can detect at this tick: a safety layer slows the robot down when
        // it cannot (warm-up, inputs rejected for a while: the outputs are then held).
        let status = pipe.status();
        if !status.detecting() && status != TickStatus::WarmingUp && pipe.unused_ticks() > 40 {
            println!("t = {:6.2} s: the bumper has been blind for {} ticks ({status:?})", s.t, pipe.unused_ticks());
        }
        if let Some(start) = pipe.take_start() {
            // React here (stop, comply, ...): the collision has just been detected.
            println!("t = {:6.2} s: collision detected ({:?} mode)", start.start, pipe.mode());
        }
        if let Some(ev) = pipe.take_event() {
            println!(
                "t = {:6.2} s: collision {:.2}-{:.2} s on {}, peak |F_c| {:.1} N along {:.2?}",
                s.t,
                ev.start,
                ev.end,
                pipe.body_names()[ev.body],
                ev.peak_force,
                ev.direction
            );
        }
    }
    let st = pipe.stats();
    println!(
        "{} ticks, {} collisions, {} ticks skipped (non-finite), {} missing ticks bridged",
        st.ticks, st.collisions, st.skipped_nonfinite, st.bridged
    );
    Ok(())
}
