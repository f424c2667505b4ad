//! Step 3: collision isolation (Paper 1 Sec. V-A, VI-D; Paper 2 Sec. III-B; Appendix C-2).
//!
//! The estimated external joint torques are band-passed with the detection filter (every tick,
//! so the filter state is continuous). During a detected collision, a joint "responds" when its
//! filtered torque crosses its threshold. Following the chain rule of Haddadin et al. — a contact
//! produces no torque on joints distal to the contact link — the *most distal* responding joint
//! bounds the hit body: the collision is isolated to the configured body group containing that
//! joint; when no configured joint responds, to the default group (the base). With groups
//! "upperarm" (the first joints) and "forearm" (joints distal to the upper arm) this is the
//! thesis's forearm/upperarm isolation; with one "arm" group it is arm vs base (Paper 2).

use crate::detect::filter::{BandPass, BandPassConfig};
use crate::error::ConfigError;
use bumper_dynamics::Model;

/// A named body group and the joints whose response isolates a collision to it.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyGroup {
    /// Name ("arm", "forearm", …).
    pub name: String,
    /// URDF joint names (1-DoF joints of the model).
    pub joints: Vec<String>,
}

/// Configuration of [`Isolator`].
#[derive(Clone, Debug, PartialEq)]
pub struct IsolationConfig {
    /// Band-pass of the joint torques (the detection band).
    pub band: BandPassConfig,
    /// Groups; a joint may belong to one group only.
    pub groups: Vec<BodyGroup>,
    /// Threshold per joint of the groups, in the order of `groups[..].joints` flattened (N·m).
    pub thresholds: Vec<f64>,
    /// The group when no configured joint responds.
    pub default_group: String,
    /// How the body is decided.
    pub method: IsolationMethod,
}

/// How the isolation stage decides the colliding body.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IsolationMethod {
    /// The thesis's rule (Paper 2 Sec. III-B): the group of the most distal configured joint
    /// whose band-passed τ̂'_j crosses its threshold, else the default group.
    #[default]
    JointTorques,
    /// Bumper's addition: the group whose wrench hypothesis leaves the least of τ̂ unexplained
    /// ([`crate::wrench::WrenchDiagnostics::residual`]), summed from the collision's start over
    /// its ticks, each tick's residual less its level before the collision (a low-pass at the
    /// identification cut-off, frozen during collisions as `F_dis` in identification: the model
    /// errors then present are common to the collision's ticks). No thresholds. While trotting
    /// the joint-torque rule decides (the feet's impacts dominate the residuals there).
    Residual,
    /// [`IsolationMethod::Residual`] among the groups the chain rule still allows: a contact
    /// produces no torque on the joints distal to the contact link, so once a joint crosses its
    /// threshold during the collision, every group all of whose joints are proximal to it (on
    /// its chain to the root) is ruled out ([`Isolator::excluded`]). The thresholds only need to
    /// sit above what pushes on proximal links and the robot's own motion put on each joint; the
    /// residual decides among what is left (with per-link hypotheses: an upper-arm push that
    /// the end-effector hypothesis would explain with a force 25–30 % too low is kept on the
    /// upper arm, and a forearm push is kept off it).
    ResidualChain,
}

/// The isolation stage.
#[derive(Clone, Debug)]
pub struct Isolator {
    names: Vec<String>,
    default_group: usize,
    /// (velocity index, threshold, group, depth) per configured joint.
    joints: Vec<(usize, f64, usize, usize)>,
    filters: Vec<BandPass<1>>,
    /// Band-passed τ̂'_j of the last tick, per configured joint.
    filtered: Vec<f64>,
    /// Per configured joint: the groups (bit g) its response rules out (all of their joints are
    /// on its chain to the root), see [`IsolationMethod::ResidualChain`].
    rules_out: Vec<u64>,
    /// The groups ruled out so far in this collision.
    excluded: u64,
    in_collision: bool,
    best: Option<(usize, usize)>, // (depth, group)
}

impl Isolator {
    /// Validates names against the model, thresholds and the band.
    pub fn new(cfg: &IsolationConfig, model: &Model) -> Result<Self, ConfigError> {
        let njoints: usize = cfg.groups.iter().map(|g| g.joints.len()).sum();
        if cfg.thresholds.len() != njoints {
            return Err(ConfigError::Length {
                what: "isolation thresholds (one per group joint)".into(),
                expected: njoints,
                found: cfg.thresholds.len(),
            });
        }
        crate::error::check_positive("isolation thresholds", &cfg.thresholds)?;
        let mut names: Vec<String> = cfg.groups.iter().map(|g| g.name.clone()).collect();
        let default_group = match names.iter().position(|n| *n == cfg.default_group) {
            Some(i) => i,
            None => {
                names.push(cfg.default_group.clone());
                names.len() - 1
            }
        };
        let mut joints: Vec<(usize, f64, usize, usize)> = Vec::new();
        let mut k = 0;
        for (gi, g) in cfg.groups.iter().enumerate() {
            for jn in &g.joints {
                let id = model.joint_id(jn).filter(|&i| model.joints[i].nv == 1).ok_or_else(|| {
                    ConfigError::UnknownName {
                        what: format!("isolation group '{}'", g.name),
                        kind: "joint",
                        name: jn.clone(),
                    }
                })?;
                let iv = model.joints[id].idx_v;
                if joints.iter().any(|(v, ..)| *v == iv) {
                    return Err(ConfigError::OutOfRange {
                        what: format!("isolation: joint '{jn}'"),
                        value: gi as f64,
                        requirement: "may belong to one group only".into(),
                    });
                }
                // Depth: number of velocity entries on the chain to the root.
                let mut depth = 0;
                let mut p = model.dof_parent[iv];
                while let Some(q) = p {
                    depth += 1;
                    p = model.dof_parent[q];
                }
                joints.push((iv, cfg.thresholds[k], gi, depth));
                k += 1;
            }
        }
        if names.len() > 64 {
            return Err(ConfigError::Length {
                what: "isolation groups (at most 64)".into(),
                expected: 64,
                found: names.len(),
            });
        }
        // Group g is ruled out by joint j when each of g's joints is a strict ancestor of j.
        let ancestor = |a: usize, mut b: usize| {
            while let Some(p) = model.dof_parent[b] {
                if p == a {
                    return true;
                }
                b = p;
            }
            false
        };
        let group_joints: Vec<Vec<usize>> =
            (0..cfg.groups.len()).map(|gi| joints.iter().filter(|j| j.2 == gi).map(|j| j.0).collect()).collect();
        let rules_out = joints
            .iter()
            .map(|&(iv, _, gj, _)| {
                let mut mask = 0u64;
                for (gi, own) in group_joints.iter().enumerate() {
                    if gi != gj && !own.is_empty() && own.iter().all(|&a| ancestor(a, iv)) {
                        mask |= 1 << gi;
                    }
                }
                mask
            })
            .collect();
        let filters = (0..joints.len()).map(|_| BandPass::<1>::new(&cfg.band)).collect::<Result<Vec<_>, _>>()?;
        let filtered = vec![0.0; joints.len()];
        Ok(Isolator {
            names,
            default_group,
            joints,
            filters,
            filtered,
            rules_out,
            excluded: 0,
            in_collision: false,
            best: None,
        })
    }

    /// Group names (configured groups, then the default group if it was not one of them).
    pub fn group_names(&self) -> &[String] {
        &self.names
    }

    /// The band-passed torques τ̂'_j (N·m) of the last tick, one per configured joint in the
    /// order of [`IsolationConfig::thresholds`].
    pub fn filtered(&self) -> &[f64] {
        &self.filtered
    }

    /// Per configured joint (in the order of [`IsolationConfig::thresholds`]): the groups (bit g
    /// of [`Isolator::group_names`]) its response rules out.
    pub fn rules_out(&self) -> &[u64] {
        &self.rules_out
    }

    /// The groups (bit g of [`Isolator::group_names`]) the chain rule has ruled out since the
    /// current collision began ([`IsolationMethod::ResidualChain`]); 0 outside collisions.
    pub fn excluded(&self) -> u64 {
        self.excluded
    }

    /// One tick with `τ̂_ext` (nv) and the detector's collision flag. Returns the isolated group
    /// index (into [`Isolator::group_names`]) while in collision, `None` otherwise.
    pub fn step(&mut self, tau_hat: &[f64], in_collision: bool) -> Option<usize> {
        if in_collision && !self.in_collision {
            self.best = None;
        }
        if !in_collision {
            self.excluded = 0;
        }
        self.in_collision = in_collision;
        for ((((iv, thr, group, depth), f), out), rules_out) in
            self.joints.iter().zip(self.filters.iter_mut()).zip(self.filtered.iter_mut()).zip(&self.rules_out)
        {
            let x = tau_hat.get(*iv).copied().unwrap_or(f64::NAN);
            let y = f.step(&[x])[0];
            *out = y;
            if in_collision && y.abs() > *thr {
                self.excluded |= rules_out;
                if self.best.is_none_or(|(d, _)| *depth > d) {
                    self.best = Some((*depth, *group));
                }
            }
        }
        if in_collision { Some(self.best.map_or(self.default_group, |(_, g)| g)) } else { None }
    }
}
