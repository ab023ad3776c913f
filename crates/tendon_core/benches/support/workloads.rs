//! Workloads shared by the criterion benchmarks (`benches/core.rs`) and `tendon bench`
//! (`crates/tendon/src/bench.rs`, which includes this file): the same data and the same
//! naive baselines in both, so their figures describe one thing.

use tendon_core::glam::{Affine3A, Quat, Vec3};
use tendon_core::skeleton::NO_PARENT;
use tendon_core::skin::{BoneWeights, PackedInfluences};

/// A small deterministic generator for benchmark data.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Uniform in `[-1, 1)`.
    pub fn signed(&mut self) -> f32 {
        self.unit() * 2.0 - 1.0
    }
    /// Each component uniform in `[-1, 1)`.
    pub fn vec(&mut self) -> Vec3 {
        Vec3::new(self.signed(), self.signed(), self.signed())
    }
}

/// Joints per benchmark skeleton.
pub const FK_JOINTS: usize = 64;

/// `skeletons` humanoid-like trees of [`FK_JOINTS`] joints (a spine with limbs of eight
/// branching off): the shared parents and each skeleton's random local rotations.
pub fn fk_rigs(skeletons: usize, rng: &mut Lcg) -> (Vec<u32>, Vec<Vec<Affine3A>>) {
    let parents = (0..FK_JOINTS)
        .map(|i| match i {
            0 => NO_PARENT,
            i if i % 8 == 1 => (i / 8 * 8) as u32,
            i => (i - 1) as u32,
        })
        .collect();
    let locals = (0..skeletons)
        .map(|_| {
            (0..FK_JOINTS)
                .map(|_| {
                    Affine3A::from_rotation_translation(
                        Quat::from_scaled_axis(rng.vec()),
                        Vec3::new(0.0, 0.2, 0.05),
                    )
                })
                .collect()
        })
        .collect();
    (parents, locals)
}

/// FK's naive baseline: every joint walks to the root, multiplying as it goes.
pub fn naive_fk(parents: &[u32], locals: &[Affine3A], models: &mut [Affine3A]) {
    for (j, out) in models.iter_mut().enumerate() {
        let mut acc = locals[j];
        let mut p = parents[j];
        while p != NO_PARENT {
            acc = locals[p as usize] * acc;
            p = parents[p as usize];
        }
        *out = acc;
    }
}

/// A skinning workload: random bind vertices and unit normals, four influences a vertex
/// over `joints` joints, and a random rigid palette.
pub struct SkinWorkload {
    /// Bind positions.
    pub positions: Vec<Vec3>,
    /// Bind normals.
    pub normals: Vec<Vec3>,
    /// Four influences a vertex.
    pub influences: PackedInfluences,
    /// One transform a joint.
    pub palette: Vec<Affine3A>,
}

/// [`SkinWorkload`] of `vertices` vertices over `joints` joints.
pub fn skin_workload(vertices: usize, joints: usize, rng: &mut Lcg) -> SkinWorkload {
    let positions = (0..vertices).map(|_| rng.vec()).collect();
    let normals = (0..vertices)
        .map(|_| rng.vec().normalize_or(Vec3::Y))
        .collect();
    let rows: Vec<Vec<(u32, f32)>> = (0..vertices)
        .map(|v| {
            let base = (v * joints / vertices.max(1)) as u32;
            (0..4)
                .map(|k| ((base + k * 3) % joints as u32, 0.1 + rng.unit()))
                .collect()
        })
        .collect();
    // Weights of 0.1 to 1.1 on existing joints: always valid.
    let influences = BoneWeights::from_rows(&rows)
        .and_then(|w| PackedInfluences::from_sparse(&w, 4))
        .unwrap_or_default();
    let palette = (0..joints)
        .map(|_| Affine3A::from_rotation_translation(Quat::from_scaled_axis(rng.vec()), rng.vec()))
        .collect();
    SkinWorkload {
        positions,
        normals,
        influences,
        palette,
    }
}
