//! Analytic checks of the metallic-roughness BRDF's CPU reference (glTF 2.0 Appendix B), which
//! the GPU is tested against pixel by pixel (tests/render_reference.rs): Fresnel at normal
//! incidence, no diffuse for metals, and white-furnace energy bounds.

use glam::Vec3;
use relief::technique::cpu::{PbrSurface, metallic_roughness, metallic_roughness_brdf};
use std::f32::consts::PI;

/// D * V at normal incidence (n = l = v = h): GGX gives 1 / (pi alpha^2), the
/// height-correlated visibility 1 / ((1 + 1) (1 + 1)).
fn dv_at_normal_incidence(roughness: f32) -> f32 {
    let alpha = roughness * roughness;
    1.0 / (PI * alpha * alpha) / 4.0
}

#[test]
fn a_dielectric_at_normal_incidence_reflects_f0_of_four_percent() {
    for roughness in [0.2, 0.5, 1.0] {
        let s = PbrSurface {
            base: Vec3::new(0.8, 0.5, 0.2),
            metallic: 0.0,
            roughness,
        };
        let (diffuse, specular) = metallic_roughness_brdf(s, Vec3::Z, Vec3::Z, Vec3::Z);
        let fresnel = specular / dv_at_normal_incidence(roughness);
        assert!(
            (fresnel - Vec3::splat(0.04)).abs().max_element() < 1e-4,
            "F = {fresnel}"
        );
        // Lambert with the light Fresnel reflected taken away: (1 - F) base / pi.
        let expected = (1.0 - 0.04) * s.base / PI;
        assert!(
            (diffuse - expected).abs().max_element() < 1e-5,
            "{diffuse} vs {expected}"
        );
    }
}

#[test]
fn a_metal_has_no_diffuse_and_its_base_colour_as_f0() {
    let base = Vec3::new(0.95, 0.64, 0.54);
    let s = PbrSurface {
        base,
        metallic: 1.0,
        roughness: 0.5,
    };
    let (_, specular) = metallic_roughness_brdf(s, Vec3::Z, Vec3::Z, Vec3::Z);
    let fresnel = specular / dv_at_normal_incidence(0.5);
    assert!((fresnel - base).abs().max_element() < 1e-4, "F = {fresnel}");
    for (l, v) in [
        (Vec3::Z, Vec3::new(0.6, 0.0, 0.8)),
        (Vec3::new(0.0, 0.8, 0.6), Vec3::new(-0.6, 0.0, 0.8)),
    ] {
        let (diffuse, _) = metallic_roughness_brdf(s, Vec3::Z, l, v);
        assert_eq!(diffuse, Vec3::ZERO, "l {l} v {v}");
    }
}

/// The fraction of light from the normal direction that a surface sends back over the
/// hemisphere of light directions (by reciprocity, its directional albedo): midpoint rule in
/// (cos theta, phi), where the measure is d cos theta d phi.
fn directional_albedo(s: PbrSurface, v: Vec3) -> Vec3 {
    let (nt, np) = (1024, 256);
    let mut sum = Vec3::ZERO;
    for i in 0..nt {
        let cos_t = (i as f32 + 0.5) / nt as f32;
        let sin_t = (1.0 - cos_t * cos_t).sqrt();
        for j in 0..np {
            let phi = 2.0 * PI * (j as f32 + 0.5) / np as f32;
            let l = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
            let (d, sp) = metallic_roughness_brdf(s, Vec3::Z, l, v);
            sum += (d + sp) * cos_t;
        }
    }
    sum * (2.0 * PI / (nt * np) as f32)
}

#[test]
fn a_white_furnace_loses_energy_but_never_creates_it() {
    // Single-scattering GGX loses energy at high roughness (no multiple bounces: a white metal
    // at roughness 0.7 returns 0.69 here, as an independent integration of Appendix B's D and V
    // gives; 1 - ln 2 = 0.31 at roughness 1 and normal view) but a white metal or a white
    // dielectric must never return more than it receives. The lower bounds catch a lost factor
    // (of pi, of 4, a squared alpha).
    let v = Vec3::new(0.5, 0.0, 0.75f32.sqrt());
    for (metallic, roughness, lowest) in [
        (1.0, 0.3, 0.95),
        (1.0, 0.7, 0.65),
        (1.0, 1.0, 0.25),
        (0.0, 0.5, 0.9),
        (0.0, 1.0, 0.85),
    ] {
        let s = PbrSurface {
            base: Vec3::ONE,
            metallic,
            roughness,
        };
        let albedo = directional_albedo(s, v).x;
        assert!(
            albedo <= 1.0 + 2e-3 && albedo >= lowest,
            "metallic {metallic} roughness {roughness}: directional albedo {albedo}"
        );
    }
}

#[test]
fn the_light_term_is_pi_brdf_cosine_and_nothing_behind_the_surface() {
    let s = PbrSurface {
        base: Vec3::splat(0.5),
        metallic: 0.0,
        roughness: 0.6,
    };
    let l = Vec3::new(0.0, 0.6, 0.8);
    let v = Vec3::new(0.3, -0.2, 0.933_809).normalize();
    let (d, sp) = metallic_roughness_brdf(s, Vec3::Z, l, v);
    let radiance = Vec3::new(1.0, 0.5, 0.25);
    let lit = metallic_roughness(s, Vec3::Z, l, v, 1.0, radiance);
    assert!((lit - radiance * PI * (d + sp) * 0.8).abs().max_element() < 1e-6);
    assert_eq!(metallic_roughness(s, Vec3::Z, -l, v, 1.0, radiance), Vec3::ZERO);
}
