//! The light a model file gets when it names none: a sun and a sky.
//!
//! A plain glTF, OBJ or PLY file often carries no light at all, and a bake
//! of it would be black. Where a scene has no punctual light, no
//! environment and no emitter that is a light source ([`is_light_source`]:
//! a lamp, not a glow map), it gets a directional **sun** of
//! [`SUN_LUX`] lux, 50° above the horizon from the front left (travelling
//! along [`SUN_DIRECTION`]), warm white, and a uniform **sky** of radiance
//! [`SKY_RADIANCE`] (blue-white) as the bake's environment. Directions do
//! not depend on the model's bounds (a directional light has no position),
//! so the same model always gets the same light; the note in
//! [`Scene::notes`] says what was added. Inside a closed model (a room
//! with a ceiling) neither reaches: `ivg init` writes the light as an
//! editable `[[light]]` to replace.

use glam::Vec3;

use crate::{Light, LightKind, Scene};

/// Illuminance of the default sun on a surface facing it.
pub const SUN_LUX: f32 = 3.0;

/// Unit direction the default sun's light travels (down, to the back right).
pub const SUN_DIRECTION: Vec3 = Vec3::new(0.454_519, -0.766_044, -0.454_519);

/// Linear RGB colour of the default sun.
pub const SUN_COLOR: Vec3 = Vec3::new(1.0, 0.95, 0.87);

/// Radiance of the default sky, every direction alike.
pub const SKY_RADIANCE: Vec3 = Vec3::new(0.30, 0.36, 0.45);

/// Whether `m`'s emission lights the place: untextured and above 1 in
/// some channel, as a lamp's radiance is (the Cornell box's light, 17).
/// Emission of at most 1 times a texture is a glow (a screen, a visor, the
/// glTF DamagedHelmet's lights): drawn, but no light for the model, whose
/// first image would otherwise be black.
pub fn is_light_source(m: &crate::Material) -> bool {
    m.emission_texture.is_none() && m.emission.max_element() > 1.0
}

/// Whether `scene` has any light: punctual, an emitter that is a light
/// source, or an environment.
pub fn has_light(scene: &Scene) -> bool {
    !scene.lights.is_empty()
        || scene.materials.iter().any(is_light_source)
        || scene
            .bake
            .environment
            .is_some_and(|e| e.max_element() > 0.0)
        || scene.bake.environment_map.is_some()
}

/// The default sun.
pub fn sun() -> Light {
    Light {
        name: "default sun".into(),
        kind: LightKind::Directional,
        color: SUN_COLOR,
        intensity: SUN_LUX,
        range: None,
        position: Vec3::ZERO,
        direction: SUN_DIRECTION,
    }
}

/// Gives `scene` the default sun and sky when it has no light (module
/// doc), noting it; returns whether it did.
pub fn give_default_light(scene: &mut Scene) -> bool {
    if has_light(scene) {
        return false;
    }
    scene.lights.push(sun());
    scene.bake.environment = Some(SKY_RADIANCE);
    scene.notes.push(format!(
        "default light: the file names no light, so a sun of {SUN_LUX} lux travelling along \
         {SUN_DIRECTION:.2} and a uniform sky of radiance {SKY_RADIANCE:.2} were added"
    ));
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_without_light_gets_the_sun_and_sky_once() {
        assert!((SUN_DIRECTION.length() - 1.0).abs() < 1e-5);
        let mut scene = Scene::default();
        assert!(give_default_light(&mut scene));
        assert_eq!(scene.lights, vec![sun()]);
        assert_eq!(scene.bake.environment, Some(SKY_RADIANCE));
        assert!(scene.notes[0].starts_with("default light"));
        assert!(!give_default_light(&mut scene), "only once");
        let mut lit = crate::default_scene();
        assert!(!give_default_light(&mut lit));
        assert!(lit.notes.is_empty());
    }

    #[test]
    fn a_lamp_is_a_light_and_a_glow_map_is_not() {
        let emitting = |emission: Vec3, textured: bool| {
            let mut scene = Scene::default();
            scene.materials.push(crate::Material {
                emission,
                emission_texture: textured.then_some(0),
                ..Default::default()
            });
            scene
        };
        assert!(has_light(&emitting(Vec3::new(17.0, 12.0, 4.0), false)));
        for glow in [
            emitting(Vec3::ONE, true),
            emitting(Vec3::splat(5.0), true),
            emitting(Vec3::ONE, false),
        ] {
            assert!(!has_light(&glow));
        }
    }
}
