//! Restart glue between a run's state and [`crate::io::checkpoint`]: what goes into a checkpoint, how it
//! comes back, and when to write one (every N steps or every T seconds of wall time, DESIGN.md section 7).
//!
//! A resumed run is bit-identical to an uninterrupted one when the velocity evaluation is deterministic:
//! the checkpoint holds every number the next step depends on (time, state, the controller's next proposal
//! and counts) exactly; the first-same-as-last velocity is not stored but recomputed from the stored state,
//! which gives the same bits (tests/scene_checkpoint.rs).

use std::time::{Duration, Instant};

use crate::io::checkpoint::{Checkpoint, ControllerRecord};
use crate::scene::error::{Result, SceneError};
use crate::scene::integrate::ControllerState;
use crate::scene::state::SceneState;

impl From<ControllerState> for ControllerRecord {
    fn from(c: ControllerState) -> Self {
        Self {
            dt: c.dt,
            accepted: c.accepted,
            rejected: c.rejected,
            last_error_norm: c.last_error_norm,
        }
    }
}

impl From<ControllerRecord> for ControllerState {
    fn from(c: ControllerRecord) -> Self {
        Self {
            dt: c.dt,
            accepted: c.accepted,
            rejected: c.rejected,
            last_error_norm: c.last_error_norm,
        }
    }
}

/// Everything a run continues from.
#[derive(Clone, Debug, PartialEq)]
pub struct RunState {
    /// Simulation time (internal units).
    pub time: f64,
    /// Accepted steps so far.
    pub step: u64,
    /// Size of the last accepted step (0 before the first).
    pub dt: f64,
    /// The adaptive step controller (for fixed steps, `dt` is the fixed step and the counts are kept).
    pub controller: ControllerState,
    /// Positions and scalar degrees of freedom.
    pub state: SceneState,
    /// Random generator state words (empty when none).
    pub rng: Vec<u64>,
}

impl RunState {
    /// The checkpoint of this state.
    pub fn to_checkpoint(&self) -> Checkpoint {
        Checkpoint {
            time: self.time,
            step: self.step,
            dt: self.dt,
            controller: self.controller.into(),
            objects: self.state.objects.clone(),
            references: self.state.references.clone(),
            scalars: self.state.scalars.clone(),
            rng: self.rng.clone(),
        }
    }

    /// The state stored in a checkpoint, checked against the scene it is resumed into: `vertex_counts[k]`
    /// vertices for object `k` and `n_scalars` scalars. Errors name what differs.
    pub fn from_checkpoint(
        c: Checkpoint,
        vertex_counts: &[usize],
        n_scalars: usize,
    ) -> Result<Self> {
        if c.objects.len() != vertex_counts.len() {
            return Err(SceneError::LengthMismatch {
                name: "checkpoint objects",
                got: c.objects.len(),
                expected: vertex_counts.len(),
                what: "the scene's moving objects",
            });
        }
        for (o, &n) in c.objects.iter().zip(vertex_counts) {
            if o.len() != n {
                return Err(SceneError::LengthMismatch {
                    name: "checkpoint object vertices",
                    got: o.len(),
                    expected: n,
                    what: "the vertex count of the scene's object at the same index",
                });
            }
        }
        if c.scalars.len() != n_scalars {
            return Err(SceneError::LengthMismatch {
                name: "checkpoint scalars",
                got: c.scalars.len(),
                expected: n_scalars,
                what: "the scene's scalar degrees of freedom (gas-law bubbles)",
            });
        }
        if !c.time.is_finite() {
            return Err(SceneError::InvalidParameter {
                name: "checkpoint time",
                value: c.time,
                allowed: "must be finite".into(),
            });
        }
        Ok(Self {
            time: c.time,
            step: c.step,
            dt: c.dt,
            controller: c.controller.into(),
            state: SceneState {
                objects: c.objects,
                references: c.references,
                scalars: c.scalars,
            },
            rng: c.rng,
        })
    }
}

/// When to write checkpoints: every `every_steps` accepted steps and/or every `every_wall` of wall-clock
/// time since the last one (either may be off).
#[derive(Clone, Debug)]
pub struct CheckpointCadence {
    every_steps: Option<u64>,
    every_wall: Option<Duration>,
    last_step: u64,
    last_wall: Instant,
}

impl CheckpointCadence {
    /// A cadence starting now at step `step`; `every_steps` must be `>= 1` and `every_wall` nonzero when
    /// given.
    pub fn new(every_steps: Option<u64>, every_wall: Option<Duration>, step: u64) -> Result<Self> {
        if every_steps == Some(0) {
            return Err(SceneError::InvalidParameter {
                name: "checkpoint every_steps",
                value: 0.0,
                allowed: "must be at least 1 (or absent)".into(),
            });
        }
        if every_wall == Some(Duration::ZERO) {
            return Err(SceneError::InvalidParameter {
                name: "checkpoint every_seconds",
                value: 0.0,
                allowed: "must be > 0 (or absent)".into(),
            });
        }
        Ok(Self {
            every_steps,
            every_wall,
            last_step: step,
            last_wall: Instant::now(),
        })
    }

    /// Whether a checkpoint is due after accepted step `step` at wall time `now`; when it is, the cadence
    /// restarts from here.
    pub fn due(&mut self, step: u64, now: Instant) -> bool {
        let by_steps = self
            .every_steps
            .is_some_and(|n| step >= self.last_step.saturating_add(n));
        let by_wall = self
            .every_wall
            .is_some_and(|d| now.duration_since(self.last_wall) >= d);
        if by_steps || by_wall {
            self.last_step = step;
            self.last_wall = now;
        }
        by_steps || by_wall
    }
}
