//! Benchmarks of the membrane force laws (not bending): elastic forces, penalties, the bubble shell, contact
//! repulsion and the intersection check on icospheres of increasing level.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hemobim::mechanics::ForceLaw;
use hemobim::mechanics::constraints::VolumePenalty;
use hemobim::mechanics::contact::ContactRepulsion;
use hemobim::mechanics::elastic::ElasticMembrane;
use hemobim::mechanics::intersection::{IntersectionOptions, find_intersections};
use hemobim::mechanics::shell::{BubbleShell, MarmottantShell, TensionLaw};
use hemobim::mesh::{TriMesh, icosphere};

/// A mildly stretched copy of `m` (x by 1.1), translated by `d`.
fn stretched(m: &TriMesh, d: [f64; 3]) -> TriMesh {
    TriMesh::new(
        m.vertices
            .iter()
            .map(|x| [1.1 * x[0] + d[0], x[1] + d[1], x[2] + d[2]])
            .collect(),
        m.faces.clone(),
    )
}

fn laws(c: &mut Criterion) {
    let mut g = c.benchmark_group("single_surface");
    for level in [3u32, 4, 5] {
        let reference = icosphere(level, 1.0).unwrap();
        let deformed = stretched(&reference, [0.0; 3]);
        let skalak = ElasticMembrane::skalak(&reference, 1.0, 10.0).unwrap();
        let nh = ElasticMembrane::neo_hookean(&reference, 1.0).unwrap();
        let vol = VolumePenalty::from_mesh(1.0, &reference).unwrap();
        let shell = BubbleShell::new(
            TensionLaw::Marmottant(MarmottantShell::new(0.9, 0.5, 0.072).unwrap()),
            0.0,
        )
        .unwrap();
        g.bench_with_input(BenchmarkId::new("skalak", level), &deformed, |b, m| {
            b.iter(|| skalak.forces(m).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("neo_hookean", level), &deformed, |b, m| {
            b.iter(|| nh.forces(m).unwrap())
        });
        g.bench_with_input(
            BenchmarkId::new("volume_penalty", level),
            &deformed,
            |b, m| b.iter(|| vol.forces(m).unwrap()),
        );
        g.bench_with_input(
            BenchmarkId::new("marmottant_shell", level),
            &deformed,
            |b, m| b.iter(|| shell.evaluate(m, 0.0).unwrap()),
        );
    }
    g.finish();
    let mut g = c.benchmark_group("two_surfaces");
    for level in [3u32, 4, 5] {
        let a = icosphere(level, 1.0).unwrap();
        let b = stretched(&a, [2.25, 0.0, 0.0]);
        let contact = ContactRepulsion::from_edge_length(1.0, 2.0, &[&a, &b], None).unwrap();
        g.bench_function(BenchmarkId::new("contact", level), |bn| {
            bn.iter(|| contact.forces(&[&a, &b], &[]).unwrap())
        });
        let opts = IntersectionOptions::default();
        g.bench_function(BenchmarkId::new("intersection_check", level), |bn| {
            bn.iter(|| find_intersections(&[&a, &b], &[], &opts).unwrap())
        });
    }
    g.finish();
    // A suspension: 27 spheres of level 3 on a 3 x 3 x 3 lattice at gaps of 0.15 radii, every neighbour pair
    // within the contact range. `per_object` is what `hemobim run` did before session 8 (one `forces_on`
    // per object: a hash of every triangle and a query of every vertex, per object), `all_pairs` what it
    // does now (one `forces` per evaluation); both give every object's nodal forces, bit for bit.
    let mut g = c.benchmark_group("suspension_contact");
    g.sample_size(10);
    let unit = icosphere(3, 1.0).unwrap();
    let spheres: Vec<TriMesh> = (0..27)
        .map(|i| {
            let p = [(i % 3) as f64, ((i / 3) % 3) as f64, (i / 9) as f64].map(|q| 2.15 * q);
            stretched(&unit, p)
        })
        .collect();
    let refs: Vec<&TriMesh> = spheres.iter().collect();
    let contact = ContactRepulsion::from_edge_length(1.0, 2.0, &refs, None).unwrap();
    g.bench_function("per_object_27", |bn| {
        bn.iter(|| {
            (0..refs.len())
                .map(|k| contact.forces_on(k, &refs, &[]).unwrap().pairs)
                .sum::<usize>()
        })
    });
    g.bench_function("all_pairs_27", |bn| {
        bn.iter(|| contact.forces(&refs, &[]).unwrap().pairs)
    });
    g.finish();
}

// The macro generates an undocumented public function; document the group here instead: all laws above.
#[allow(missing_docs)]
mod group {
    use super::{criterion_group, laws};
    criterion_group!(benches, laws);
}
use group::benches;
criterion_main!(benches);
