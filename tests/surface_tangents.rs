//! Tangent generation: the hard cases one by one, built-in meshes against their analytic frames, and `ensure_tangents`
//! (which, given a method, must give `generate_tangents`' output from the mesh taken by value).

use glam::{Vec2, Vec3, Vec4};
use relief::surface::{
    BUILTIN_NAMES, Mesh, TangentError, TangentMethod, TangentOutput, builtin, ensure_tangents, generate_tangents,
};

const METHODS: [TangentMethod; 2] = [TangentMethod::Lengyel, TangentMethod::MikkTSpace];

/// Generates tangents and checks the contract every output tangent must meet: finite, unit
/// within 1e-5, orthogonal to the unit normal within 1e-5, |w| = 1, and attributes/indices
/// consistent with the split vertices.
fn check(mesh: &Mesh, method: TangentMethod) -> TangentOutput {
    let out = generate_tangents(mesh, method).unwrap_or_else(|e| panic!("{method:?}: {e}"));
    // The owned call extends the mesh's arrays in place: the same output.
    let owned = ensure_tangents(mesh.clone(), Some(method)).unwrap();
    assert!(
        owned == out,
        "{method:?}: the owned call differs from generate_tangents"
    );
    let m = &out.mesh;
    let t = m.tangents.as_ref().expect("tangents");
    assert_eq!(t.len(), m.positions.len());
    assert_eq!(m.positions.len(), mesh.positions.len() + out.split_vertices);
    assert_eq!(m.normals.len(), m.positions.len());
    assert_eq!(m.uvs.len(), m.positions.len());
    assert_eq!(m.indices.len(), mesh.indices.len());
    for (k, (a, b)) in mesh.indices.iter().zip(&m.indices).enumerate() {
        // A split copy has the original's position, normal and uv.
        let (a, b) = (*a as usize, *b as usize);
        assert!(b == a || b >= mesh.positions.len(), "corner {k}: {a} -> {b}");
        assert_eq!(
            (m.positions[b], m.uvs[b], m.normals[b]),
            (mesh.positions[a], mesh.uvs[a], mesh.normals[a])
        );
    }
    for (i, (t, n)) in t.iter().zip(&m.normals).enumerate() {
        let n = n.normalize();
        assert!(t.is_finite(), "{method:?} vertex {i}: {t}");
        assert!(
            (t.truncate().length() - 1.0).abs() < 1e-5,
            "{method:?} vertex {i} not unit: {t}"
        );
        assert!(
            t.truncate().dot(n).abs() < 1e-5,
            "{method:?} vertex {i} not orthogonal to {n}: {t}"
        );
        assert!(t.w == 1.0 || t.w == -1.0, "{method:?} vertex {i}: w = {}", t.w);
    }
    out
}

/// A mesh from triangles given as (position, uv) corners, all normals +Z, no sharing.
fn triangles(corners: &[(Vec3, Vec2)]) -> Mesh {
    Mesh {
        positions: corners.iter().map(|c| c.0).collect(),
        normals: vec![Vec3::Z; corners.len()],
        uvs: corners.iter().map(|c| c.1).collect(),
        tangents: None,
        indices: (0..corners.len() as u32).collect(),
    }
}

fn tangent(out: &TangentOutput, v: usize) -> Vec4 {
    out.mesh.tangents.as_ref().unwrap()[v]
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

/// The quad with a degenerate triangle appended that shares the quad's vertex 0.
fn quad_plus(p: [Vec3; 3], uv: [Vec2; 3]) -> Mesh {
    let mut m = builtin("quad").unwrap();
    let base = m.positions.len() as u32;
    m.positions.extend(p);
    m.uvs.extend(uv);
    m.normals.extend([Vec3::Z; 3]);
    m.indices.extend([0, base + 1, base + 2]);
    m.positions[base as usize] = m.positions[0];
    m
}

#[test]
fn zero_area_triangle_contributes_nothing() {
    for method in METHODS {
        let p = [Vec3::ZERO, Vec3::new(-1.0, 1.0, 0.0), Vec3::new(-1.0, 1.0, 0.0)];
        let out = check(
            &quad_plus(p, [Vec2::ZERO, Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.5)]),
            method,
        );
        assert_eq!(out.degenerate_triangles, 1, "{method:?}");
        assert!(
            close(tangent(&out, 0).truncate(), Vec3::X, 1e-6),
            "{method:?}: {}",
            tangent(&out, 0)
        );
    }
}

#[test]
fn uv_determinant_zero_and_1e_12_contribute_nothing() {
    for det in [0.0f32, 1e-12] {
        for method in METHODS {
            // uv (0,0), (1,0), (1, det): the uv triangle's determinant is `det`.
            let p = [
                Vec3::new(-1.0, 1.0, 0.0),
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.5, 0.9, 0.0),
            ];
            let uv = [Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(1.0, det)];
            let out = check(&quad_plus(p, uv), method);
            assert_eq!(out.degenerate_triangles, 1, "det {det} {method:?}");
            assert!(
                close(tangent(&out, 0).truncate(), Vec3::X, 1e-6),
                "det {det} {method:?}: {}",
                tangent(&out, 0)
            );
        }
    }
}

#[test]
fn identical_uvs_give_a_fallback_tangent() {
    for method in METHODS {
        let c = |x: f32, y: f32| (Vec3::new(x, y, 0.0), Vec2::splat(0.3));
        let out = check(&triangles(&[c(0.0, 0.0), c(1.0, 0.0), c(0.0, 1.0)]), method);
        assert_eq!(out.degenerate_triangles, 1);
        // Deterministic: the same answer at every vertex (nothing to tell them apart).
        let t0 = tangent(&out, 0);
        assert!((1..3).all(|v| tangent(&out, v) == t0), "{method:?}");
    }
}

#[test]
fn mirrored_half_of_quad_mirrored_has_w_minus_one() {
    for method in METHODS {
        let out = check(&builtin("quad_mirrored").unwrap(), method);
        let m = &out.mesh;
        for tri in m.indices.chunks_exact(3) {
            let centre_x: f32 = tri.iter().map(|&i| m.positions[i as usize].x).sum::<f32>() / 3.0;
            let (w, t) = if centre_x < 0.0 {
                (-1.0, Vec3::NEG_X)
            } else {
                (1.0, Vec3::X)
            };
            for &i in tri {
                let tan = tangent(&out, i as usize);
                assert_eq!(tan.w, w, "{method:?} vertex {i}");
                assert!(close(tan.truncate(), t, 1e-6), "{method:?} vertex {i}: {tan}");
            }
        }
    }
}

#[test]
fn vertex_shared_by_mirrored_and_unmirrored_triangles_is_split() {
    for method in METHODS {
        let mesh = builtin("quad_mirrored").unwrap();
        let out = check(&mesh, method);
        // The two centre-line vertices (x = 0) each get one copy.
        assert_eq!(out.split_vertices, 2, "{method:?}");
        let centre: Vec<usize> = (0..out.mesh.positions.len())
            .filter(|&v| out.mesh.positions[v].x == 0.0)
            .collect();
        assert_eq!(centre.len(), 4, "{method:?}");
        let ws: Vec<f32> = centre.iter().map(|&v| tangent(&out, v).w).collect();
        assert_eq!(ws.iter().filter(|&&w| w == 1.0).count(), 2, "{method:?}: {ws:?}");
        for &v in &centre {
            let t = tangent(&out, v);
            assert!(close(t.truncate(), Vec3::X * t.w, 1e-6), "{method:?} vertex {v}: {t}");
        }
    }
}

#[test]
fn tangent_parallel_to_normal_after_projection_falls_back_orthogonally() {
    for method in METHODS {
        // The uv tangent of the quad is +X; the vertex normals claim +X too.
        let mut mesh = builtin("quad").unwrap();
        mesh.normals = vec![Vec3::X; 4];
        let out = check(&mesh, method);
        for v in 0..4 {
            let t = tangent(&out, v);
            assert!(t.truncate().dot(Vec3::X).abs() < 1e-5, "{method:?} vertex {v}: {t}");
        }
        if method == TangentMethod::Lengyel {
            // B survives (+Y), so T = w * cross(B, N) = -Z, deterministic.
            assert!(
                close(tangent(&out, 0).truncate(), Vec3::NEG_Z, 1e-6),
                "{}",
                tangent(&out, 0)
            );
        }
    }
}

/// Lengyel (f64, per-triangle normalised) is tested at exactly 1e-6 and 1e6. MikkTSpace runs in
/// f32: rounding the scaled input moves its seam-vertex tangents next to the sphere's poles by up
/// to ~1e-5 (measured 1.03e-5 at 1e-6), its own sensitivity rather than a scale problem. It is
/// tested at the power-of-two scales nearest 1e-6 and 1e6, where scaling is exact and our
/// normalisation must make the result identical to unit scale.
fn scales(method: TangentMethod) -> [f32; 2] {
    match method {
        TangentMethod::Lengyel => [1e-6, 1e6],
        TangentMethod::MikkTSpace => [2f32.powi(-20), 2f32.powi(20)],
    }
}

#[test]
fn tiny_and_huge_coordinates_give_the_unit_scale_tangents() {
    for name in ["sphere", "torus_mirrored"] {
        for method in METHODS {
            let unit = check(&builtin(name).unwrap(), method);
            for scale in scales(method) {
                let mut mesh = builtin(name).unwrap();
                mesh.positions.iter_mut().for_each(|p| *p *= scale);
                let scaled = check(&mesh, method);
                assert_eq!(scaled.split_vertices, unit.split_vertices, "{name} {method:?} x{scale}");
                let (a, b) = (
                    unit.mesh.tangents.as_ref().unwrap(),
                    scaled.mesh.tangents.as_ref().unwrap(),
                );
                let mut worst = 0.0f32;
                for (v, (a, b)) in a.iter().zip(b).enumerate() {
                    assert_eq!(a.w, b.w, "{name} {method:?} x{scale} v{v}");
                    worst = worst.max((a.truncate() - b.truncate()).abs().max_element());
                }
                println!("{name} {method:?} x{scale}: worst component difference {worst:e}");
                assert!(worst <= 1e-5, "{name} {method:?} x{scale}: {worst}");
            }
        }
    }
}

#[test]
fn unused_vertices_get_a_deterministic_orthogonal_tangent() {
    for method in METHODS {
        let mut mesh = builtin("quad").unwrap();
        mesh.positions.push(Vec3::new(5.0, 5.0, 5.0));
        mesh.normals.push(Vec3::new(0.0, 0.0, -2.0));
        mesh.uvs.push(Vec2::ZERO);
        let out = check(&mesh, method);
        // Axis least aligned with -Z is X.
        assert_eq!(tangent(&out, 4), Vec4::new(1.0, 0.0, 0.0, 1.0), "{method:?}");
    }
}

#[test]
fn nan_and_inf_are_errors_naming_the_vertex() {
    let cases: [(&str, fn(&mut Mesh)); 4] = [
        ("position", |m| m.positions[2].y = f32::NAN),
        ("position", |m| m.positions[2].z = f32::INFINITY),
        ("uv", |m| m.uvs[2].x = f32::NAN),
        ("uv", |m| m.uvs[2].y = f32::NEG_INFINITY),
    ];
    for (attribute, spoil) in cases {
        for method in METHODS {
            let mut mesh = builtin("quad").unwrap();
            spoil(&mut mesh);
            let err = generate_tangents(&mesh, method).unwrap_err();
            assert_eq!(err, TangentError::NonFinite { vertex: 2, attribute }, "{method:?}");
            assert!(err.to_string().contains("vertex 2"), "{err}");
        }
    }
    let mut mesh = builtin("quad").unwrap();
    mesh.normals[1] = Vec3::new(f32::NAN, 0.0, 1.0);
    assert_eq!(
        ensure_tangents(mesh, None).unwrap_err(),
        TangentError::NonFinite {
            vertex: 1,
            attribute: "normal"
        }
    );
}

#[test]
fn malformed_indices_are_errors() {
    let mut mesh = builtin("quad").unwrap();
    mesh.indices.push(0);
    let err = generate_tangents(&mesh, TangentMethod::Lengyel).unwrap_err();
    assert_eq!(err, TangentError::IndexCount { count: 7 });
    let mut mesh = builtin("quad").unwrap();
    mesh.indices[4] = 9;
    let err = generate_tangents(&mesh, TangentMethod::MikkTSpace).unwrap_err();
    assert_eq!(
        err,
        TangentError::IndexOutOfRange {
            triangle: 1,
            index: 9,
            vertex_count: 4
        }
    );
    assert!(err.to_string().contains("triangle 1 uses vertex 9"), "{err}");
    let mut mesh = builtin("quad").unwrap();
    mesh.uvs.pop();
    assert!(matches!(
        generate_tangents(&mesh, TangentMethod::Lengyel),
        Err(TangentError::AttributeCount { .. })
    ));
}

/// The analytic tangent (dP/du of the surface parameter, times w) and the expected w, or `None`
/// where the frame is undefined (sphere poles) or ambiguous (on the mirror line).
fn analytic(name: &str, p: Vec3, n: Vec3) -> Option<(Vec3, f32)> {
    let mirrored = name.ends_with("_mirrored");
    let base = name.trim_end_matches("_mirrored");
    let (t, u_param_below_half) = match base {
        "quad" => (Vec3::X, p.x < 0.0),
        "cube" => {
            // Per-face right axis, as laid out in mesh.rs (right x up = normal).
            let right = if n.z.abs() > 0.5 {
                Vec3::X * n.z.signum()
            } else if n.x.abs() > 0.5 {
                Vec3::NEG_Z * n.x.signum()
            } else {
                Vec3::X
            };
            (right, p.dot(right) < 0.0)
        }
        "sphere" | "torus" => {
            // The frame is undefined at the poles, and the ring next to a pole is so skinny
            // that the seam vertices there lean by ~6 degrees: test away from them.
            if n.y.abs() > 0.95 {
                return None;
            }
            // dP/du is horizontal, along the longitude direction cross(Y, radial).
            let radial = Vec3::new(p.x, 0.0, p.z);
            // Parameter u < 0.5 is phi in (0, pi), i.e. x > 0.
            (Vec3::Y.cross(radial).normalize(), p.x > 0.0)
        }
        _ => unreachable!(),
    };
    let on_mirror_line = mirrored && {
        let off = if base == "sphere" || base == "torus" {
            p.x.abs()
        } else {
            p.dot(t).abs()
        };
        off < 1e-4
    };
    if on_mirror_line {
        return None;
    }
    let w = if mirrored && u_param_below_half { -1.0 } else { 1.0 };
    Some((t * w, w))
}

#[test]
fn builtin_meshes_match_their_analytic_frames() {
    for &name in BUILTIN_NAMES {
        for method in METHODS {
            let out = check(&builtin(name).unwrap(), method);
            let m = &out.mesh;
            let mut checked = 0;
            for (v, t) in m.tangents.as_ref().unwrap().iter().enumerate() {
                let Some((expected, w)) = analytic(name, m.positions[v], m.normals[v]) else {
                    continue;
                };
                assert_eq!(t.w, w, "{name} {method:?} vertex {v} at {}", m.positions[v]);
                // Flat faces are exact. On the tessellated sphere and torus a vertex on the uv
                // seam sees triangles on one side only, whose chords lean by half a segment
                // (360/32/2 = 5.6 degrees, cos = 0.9952): allow 6 degrees (0.9945).
                assert!(
                    t.truncate().dot(expected) > 0.9945,
                    "{name} {method:?} vertex {v}: {t} vs {expected}"
                );
                checked += 1;
            }
            assert!(
                checked * 2 >= m.positions.len(),
                "{name}: only {checked} vertices checked"
            );
        }
    }
}

#[test]
fn mirrored_builtins_split_only_on_the_mirror_line() {
    for name in ["quad_mirrored", "cube_mirrored", "sphere_mirrored", "torus_mirrored"] {
        let out = check(&builtin(name).unwrap(), TangentMethod::Lengyel);
        for v in builtin(name).unwrap().positions.len()..out.mesh.positions.len() {
            let p = out.mesh.positions[v];
            assert!(
                analytic(name, p, out.mesh.normals[v]).is_none() || p.x.abs() < 1e-4,
                "{name}: split at {p}"
            );
        }
        assert!(out.split_vertices > 0, "{name}");
        assert_eq!(
            check(
                &builtin(name.trim_end_matches("_mirrored")).unwrap(),
                TangentMethod::Lengyel
            )
            .split_vertices,
            0
        );
    }
}

#[test]
fn supplied_tangents_are_kept_unless_regeneration_is_asked_for() {
    let mut mesh = builtin("quad").unwrap();
    let supplied = vec![Vec4::new(0.0, 1.0, 0.0, -1.0); 4];
    mesh.tangents = Some(supplied.clone());
    let kept = ensure_tangents(mesh.clone(), None).unwrap();
    assert_eq!(kept.mesh.tangents.as_ref(), Some(&supplied));
    let regenerated = ensure_tangents(mesh.clone(), Some(TangentMethod::Lengyel)).unwrap();
    assert_eq!(regenerated.mesh.tangents.unwrap()[0], Vec4::new(1.0, 0.0, 0.0, 1.0));
    mesh.tangents = None;
    let generated = ensure_tangents(mesh.clone(), None).unwrap();
    assert_eq!(generated.mesh.tangents.unwrap()[0], Vec4::new(1.0, 0.0, 0.0, 1.0));
    mesh.tangents = Some(vec![Vec4::X; 3]);
    assert!(matches!(
        ensure_tangents(mesh, None),
        Err(TangentError::AttributeCount {
            attribute: "tangents",
            ..
        })
    ));
}
