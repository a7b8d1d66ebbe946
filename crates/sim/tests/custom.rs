//! Uploaded meshes made into catalog objects: decomposition, mass, the drop test and the seed
//! replay, on the project's own fixtures.

use dexfly_core::{ObjectId, Shape, Task};
use dexfly_mesh::{Mesh, fixtures};
use dexfly_sim::catalog::{Catalog, Category, Geometry, Mass, ObjectProperties};
use dexfly_sim::custom::{
    DECOMPOSE_MAX_TRIANGLES, Decomposition, RENDER_MAX_TRIANGLES, decompose, prepare, rest_check,
};
use dexfly_sim::seed::record_seed;
use dexfly_sim::world::{SimConfig, SimWorld};

fn props(category: Category, tasks: Vec<Task>) -> ObjectProperties {
    ObjectProperties {
        name: "fixture".into(),
        category,
        mass: Mass::Kg(0.2),
        friction: 0.9,
        restitution: 0.1,
        color: [0.8, 0.3, 0.2, 1.0],
        tasks,
    }
}

#[test]
fn the_mug_becomes_a_resting_object_of_several_hulls() {
    let cat = Catalog::bundled().unwrap();
    let seed = record_seed(&cat, Task::Grasp, 0, SimConfig::default()).unwrap();
    let id = ObjectId::parse("u1_mug").unwrap();
    let mug = fixtures::mug();
    let p = prepare(
        &cat,
        id.clone(),
        &mug,
        &props(Category::Cup, vec![Task::Grasp, Task::Lift]),
        &Decomposition::smoke(),
        &[&seed],
    )
    .unwrap();
    // A cup's concavity cannot be one hull: walls, bottom and handle come apart.
    assert!(p.hull_count >= 3, "{} hulls", p.hull_count);
    let Geometry::Hulls { hulls } = &p.object.geometry else {
        panic!("not hulls")
    };
    assert_eq!(hulls.len(), p.hull_count);
    // Centred on its bounding box.
    let (lo, hi) = p.object.geometry.aabb();
    for k in 0..3 {
        assert!((lo[k] + hi[k]).abs() < 0.01, "axis {k}: {lo:?} {hi:?}");
    }
    // The hulls fill about the mesh's solid volume (voxelised: the walls come out thicker).
    let solid = mug.signed_volume() as f32;
    assert!(
        p.volume_m3 > 0.7 * solid && p.volume_m3 < 3.0 * solid,
        "{} vs {solid}",
        p.volume_m3
    );
    assert!((p.mass_kg - 0.2).abs() < 1e-6);
    assert!(p.rest.rests, "{:?}", p.rest);
    // Grasp's seed replayed on it: ran (its outcome is information, not a gate).
    assert_eq!(p.seeds.len(), 1);
    assert_eq!(p.seeds[0].task, Task::Grasp);
    assert!(p.seeds[0].steps > 0);
    // The catalog takes it after its own objects, once.
    let with = cat.clone().with_objects([p.object.clone()]).unwrap();
    assert_eq!(with.objects().len(), cat.objects().len() + 1);
    assert!(with.object(&id).is_ok());
    assert!(
        with.with_objects([p.object.clone()]).is_err(),
        "duplicate id"
    );
}

#[test]
fn fixtures_rest_and_a_cone_on_its_tip_does_not() {
    let cat = Catalog::bundled().unwrap();
    let env = &cat.environments()[0];
    let d = Decomposition::smoke();
    for (name, mesh, rests) in [
        ("l_bracket", fixtures::l_bracket(), true),
        ("torus", fixtures::torus(0.05, 0.015, 32, 16), true),
        ("box", fixtures::cuboid([0.06, 0.04, 0.05]), true),
        (
            "cone on its tip",
            fixtures::lathe(&[(0.0, 0.0), (0.04, 0.1), (0.0, 0.1)], 24),
            false,
        ),
    ] {
        let (centred, _) = dexfly_sim::custom::centred(&mesh).unwrap();
        let hulls = decompose(&centred, &d).unwrap();
        let spec = dexfly_sim::catalog::ObjectSpec::new(
            ObjectId::parse("u2_fixture").unwrap(),
            Geometry::Hulls { hulls },
            &props(Category::Irregular, vec![Task::Grasp]),
        )
        .unwrap();
        let r = rest_check(&spec, env).unwrap();
        assert_eq!(r.rests, rests, "{name}: {r:?}");
    }
}

#[test]
fn pour_and_bad_decomposition_settings_are_refused() {
    let cat = Catalog::bundled().unwrap();
    let id = ObjectId::parse("u3_x").unwrap();
    let cube: Mesh = fixtures::cuboid([0.05; 3]);
    let e = prepare(
        &cat,
        id.clone(),
        &cube,
        &props(Category::Box, vec![Task::Pour]),
        &Decomposition::smoke(),
        &[],
    )
    .unwrap_err();
    assert!(e.to_string().contains("pour needs a container"), "{e}");
    let bad = Decomposition {
        resolution: 4,
        ..Decomposition::smoke()
    };
    let e = prepare(
        &cat,
        id,
        &cube,
        &props(Category::Box, vec![Task::Grasp]),
        &bad,
        &[],
    )
    .unwrap_err();
    assert!(e.to_string().contains("resolution"), "{e}");
}

#[test]
fn a_fine_mesh_is_decimated_for_the_decomposition_and_drawn_as_its_surface() {
    let cat = Catalog::bundled().unwrap();
    let seed = record_seed(&cat, Task::Grasp, 0, SimConfig::default()).unwrap();
    // 25 600 triangles: over the decomposition's cap.
    let torus = fixtures::torus(0.04, 0.012, 160, 80);
    assert!(torus.triangles.len() > DECOMPOSE_MAX_TRIANGLES);
    let id = ObjectId::parse("u2_ring").unwrap();
    let p = prepare(
        &cat,
        id.clone(),
        &torus,
        &props(Category::Irregular, vec![Task::Grasp]),
        &Decomposition::smoke(),
        &[],
    )
    .unwrap();
    let t = p.triangles.unwrap();
    assert_eq!(t.uploaded, torus.triangles.len());
    assert!(t.decomposed <= DECOMPOSE_MAX_TRIANGLES, "{t:?}");
    assert!(t.drawn <= RENDER_MAX_TRIANGLES && t.drawn > 100, "{t:?}");
    let drawn = p.object.render_mesh.clone().unwrap();
    assert_eq!(drawn.triangles.len(), t.drawn);
    // The world draws that surface for the object, and collides with the hulls.
    let with = cat.clone().with_objects([p.object.clone()]).unwrap();
    let mut scenario = seed.meta.scenario.clone();
    scenario.object_id = id;
    let world = SimWorld::new(&with, &scenario, 0, SimConfig::default()).unwrap();
    let object: Vec<_> = world
        .scene()
        .into_iter()
        .filter(|s| s.frame == "object")
        .collect();
    assert_eq!(object.len(), 1);
    let Shape::Mesh { triangles, .. } = &object[0].shape else {
        panic!("not a mesh: {:?}", object[0].shape)
    };
    assert_eq!(triangles.len(), t.drawn);
    // A catalog object is still drawn as its colliders.
    let builtin = SimWorld::new(&cat, &seed.meta.scenario, 0, SimConfig::default()).unwrap();
    assert!(
        builtin
            .scene()
            .iter()
            .filter(|s| s.frame == "object")
            .all(|s| !matches!(s.shape, Shape::Mesh { .. }))
    );
}
