//! What the backends need of a scene, for scenes built in code: [`Scene::validate`] checks any
//! [`Scene`] before it is rendered, so that a scene they cannot trace (a depth past the scalar
//! reference's stack, a size past the framebuffer's, a radius <= 0, a NaN) is refused rather
//! than crashing or rendering garbage. Also the warnings of scenes that are valid but probably
//! not what their author meant.
//!
//! The TOML loader enforces these rules and more on files, with their locations: colours of
//! 0..255 and `reflective` of 0..1 are rules of the format, not of tracing (a channel past 255
//! only clamps), and an animation interpolating up to 255 may round to 255.00002, so here those
//! only need to be finite.

use glam::{Mat3, Vec3};

use super::{
    check_depth, check_samples, check_size, Light, RenderOverrides, Scene, Sphere, MAX_SPHERES,
};
use crate::error::SceneError;

/// How errors of a scene built in code name it.
const IN_MEMORY: &str = "<scene>";

fn refuse(key: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError {
        file: IN_MEMORY.to_owned(),
        location: None,
        key: Some(key.into()),
        message: message.into(),
    }
}

/// `rule` must hold for `value`, or the error says so with what was found.
fn check(
    holds: bool,
    key: &str,
    rule: &str,
    found: impl std::fmt::Debug,
) -> Result<(), SceneError> {
    obeys(holds, rule, found).map_err(|message| refuse(key, message))
}

/// `rule` must hold, or the message says so with what was found: for the checks of each
/// sphere, whose key is only written out for the one that breaks a rule (formatting a key for
/// each of a million valid spheres took longer than tracing them).
fn obeys(holds: bool, rule: &str, found: impl std::fmt::Debug) -> Result<(), String> {
    if holds {
        Ok(())
    } else {
        Err(format!("{rule}, got {found:?}"))
    }
}

const FINITE: &str = "must be finite";

fn finite_vector(value: Vec3, key: &str) -> Result<(), SceneError> {
    check(value.is_finite(), key, FINITE, value.to_array())
}

fn finite_matrix(value: Mat3, key: &str) -> Result<(), SceneError> {
    check(value.is_finite(), key, FINITE, value.to_cols_array())
}

/// The first rule `sphere` breaks: the field's name and the message.
fn sphere_problem(sphere: &Sphere) -> Result<(), (&'static str, String)> {
    let finite = |value: Vec3| obeys(value.is_finite(), FINITE, value.to_array());
    finite(sphere.center).map_err(|message| ("center", message))?;
    let radius = sphere.radius;
    obeys(
        radius.is_finite() && radius > 0.0,
        "must be finite and > 0",
        radius,
    )
    .map_err(|message| ("radius", message))?;
    finite(sphere.color).map_err(|message| ("color", message))?;
    if let Some(specular) = sphere.specular {
        obeys(
            specular.is_finite() && specular >= 0.0,
            "must be finite and >= 0 (None is matte)",
            specular,
        )
        .map_err(|message| ("specular", message))?;
    }
    let reflective = sphere.reflective;
    obeys(reflective.is_finite(), FINITE, reflective).map_err(|message| ("reflective", message))
}

impl Scene {
    /// Checks every rule that a scene file obeys (SCENES.md and raypack's limits), so that a
    /// scene built in code is as safe to render as a loaded one. The error names the key
    /// (`spheres[2].radius`) in the file `<scene>`.
    pub fn validate(&self) -> Result<(), SceneError> {
        let render = &self.render;
        check_size(render.width, render.height).map_err(|message| refuse("render", message))?;
        check_depth(render.recursion_depth)
            .map_err(|message| refuse("render.recursion_depth", message))?;
        check_samples(render.samples).map_err(|message| refuse("render.samples", message))?;
        finite_vector(render.background, "render.background")?;
        let epsilon = render.epsilon;
        check(
            epsilon >= 0.0 && epsilon.is_finite(),
            "render.epsilon",
            "must be finite and >= 0",
            epsilon,
        )?;

        let camera = &self.camera;
        finite_vector(camera.position, "camera.position")?;
        finite_matrix(camera.rotation, "camera.rotation")?;
        if let Some((width, height)) = camera.viewport {
            let positive = [width, height]
                .iter()
                .all(|side| side.is_finite() && *side > 0.0);
            check(
                positive,
                "camera.viewport",
                "must be finite and > 0",
                [width, height],
            )?;
        }
        let plane = camera.projection_plane;
        check(
            plane.is_finite() && plane > 0.0,
            "camera.projection_plane",
            "must be finite and > 0",
            plane,
        )?;

        check(
            self.spheres.len() <= MAX_SPHERES,
            "spheres",
            &format!("must hold at most {MAX_SPHERES} spheres"),
            self.spheres.len(),
        )?;
        for (index, sphere) in self.spheres.iter().enumerate() {
            sphere_problem(sphere)
                .map_err(|(name, message)| refuse(format!("spheres[{index}].{name}"), message))?;
        }
        for (index, light) in self.lights.iter().enumerate() {
            let key = |name: &str| format!("lights[{index}].{name}");
            let intensity = light.intensity();
            check(
                intensity.is_finite() && intensity >= 0.0,
                &key("intensity"),
                "must be finite and >= 0",
                intensity,
            )?;
            match *light {
                Light::Ambient { .. } => {}
                Light::Point { position, .. } => finite_vector(position, &key("position"))?,
                Light::Directional { direction, .. } => {
                    let squared = direction.length_squared();
                    let rule = "must have a squared length that is > 0 and finite in f32";
                    check(
                        squared > 0.0 && squared.is_finite(),
                        &key("direction"),
                        rule,
                        direction.to_array(),
                    )?;
                }
            }
        }
        Ok(())
    }

    /// What is probably a mistake in a valid scene, one message each: colours written as 0..1.
    pub fn warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        let at_most_one = |colour: Vec3| colour.max_element() <= 1.0;
        let colours_at_most_one = !self.spheres.is_empty()
            && self.spheres.iter().all(|sphere| at_most_one(sphere.color))
            && at_most_one(self.render.background);
        if colours_at_most_one {
            warnings.push(
                "every colour is at most 1, but colours go from 0 to 255 (as in the book), so the \
                 image will be nearly black; write red as [255, 0, 0]"
                    .to_owned(),
            );
        }
        warnings
    }
}

impl RenderOverrides {
    /// The warning for an override of the image size that changes its aspect while the scene
    /// gives `camera.viewport` explicitly: the viewport keeps its shape, so the image is
    /// stretched. (Without an explicit viewport, it follows the image and pixels stay square.)
    pub fn stretch_warning(&self, scene: &Scene) -> Option<String> {
        let (viewport_width, viewport_height) = scene.camera.viewport?;
        if self.width.is_none() && self.height.is_none() {
            return None;
        }
        let width = self.width.unwrap_or(scene.render.width);
        let height = self.height.unwrap_or(scene.render.height);
        let aspect = |w: f64, h: f64| w / h;
        let image = aspect(f64::from(width), f64::from(height));
        let before = aspect(
            f64::from(scene.render.width),
            f64::from(scene.render.height),
        );
        let viewport = aspect(f64::from(viewport_width), f64::from(viewport_height));
        let differs = |a: f64, b: f64| (a / b - 1.0).abs() > 1e-3;
        (differs(image, before) && differs(image, viewport)).then(|| {
            format!(
                "the image is {width}x{height} (aspect {image:.3}) but camera.viewport is \
                 {viewport_width}x{viewport_height} (aspect {viewport:.3}), so the image will be \
                 stretched; keep the scene's aspect or change its viewport"
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{book, Sphere};

    fn refused(change: impl FnOnce(&mut Scene)) -> String {
        let mut scene = book::reflections();
        change(&mut scene);
        scene.validate().expect_err("invalid").to_string()
    }

    #[test]
    fn the_book_scene_is_valid() {
        assert_eq!(book::reflections().validate(), Ok(()));
        assert!(book::reflections().warnings().is_empty());
    }

    #[test]
    fn what_tracing_needs_holds_for_scenes_built_in_code() {
        for (message, change) in [
            (
                "render.recursion_depth recursion_depth must be from 0 to 64, got 1000000",
                Box::new(|s: &mut Scene| s.render.recursion_depth = 1_000_000)
                    as Box<dyn FnOnce(&mut Scene)>,
            ),
            (
                "render width must be",
                Box::new(|s: &mut Scene| s.render.width = 0),
            ),
            (
                "render.epsilon must be finite and >= 0, got NaN",
                Box::new(|s: &mut Scene| s.render.epsilon = f32::NAN),
            ),
            (
                "render.background must be finite",
                Box::new(|s: &mut Scene| s.render.background = Vec3::splat(f32::NAN)),
            ),
            (
                "camera.position must be finite",
                Box::new(|s: &mut Scene| s.camera.position.x = f32::INFINITY),
            ),
            (
                "camera.viewport must be finite and > 0",
                Box::new(|s: &mut Scene| s.camera.viewport = Some((1.0, 0.0))),
            ),
            (
                "camera.projection_plane must be",
                Box::new(|s: &mut Scene| s.camera.projection_plane = -1.0),
            ),
            (
                "spheres[1].radius must be finite and > 0, got -2.0",
                Box::new(|s: &mut Scene| s.spheres[1].radius = -2.0),
            ),
            (
                "spheres[0].color must be finite",
                Box::new(|s: &mut Scene| s.spheres[0].color.y = f32::INFINITY),
            ),
            (
                "spheres[0].specular must be",
                Box::new(|s: &mut Scene| s.spheres[0].specular = Some(f32::NAN)),
            ),
            (
                "spheres[2].reflective must be finite",
                Box::new(|s: &mut Scene| s.spheres[2].reflective = f32::NAN),
            ),
            (
                "lights[0].intensity must be",
                Box::new(|s: &mut Scene| s.lights[0] = Light::Ambient { intensity: -1.0 }),
            ),
            (
                "lights[1].direction must have a squared length",
                Box::new(|s: &mut Scene| {
                    s.lights[1] = Light::Directional {
                        intensity: 1.0,
                        direction: Vec3::splat(1e-30),
                    }
                }),
            ),
        ] {
            let error = refused(change);
            assert!(error.starts_with("<scene>: "), "{error}");
            assert!(error.contains(message), "{message:?} in {error:?}");
        }
    }

    #[test]
    fn every_frame_of_an_animation_is_valid() {
        // Its colour keyframes interpolate to 255.00002 on some frames: rounding, not a mistake.
        let source = include_str!("../../scenes/animation/orbit.toml");
        let animation = crate::scene::parse_animation(source, "orbit.toml").unwrap();
        for frame in 0..animation.frames() {
            assert_eq!(
                animation.scene_at(frame).validate(),
                Ok(()),
                "frame {frame}"
            );
        }
    }

    #[test]
    fn colours_written_as_fractions_are_warned_about() {
        let mut scene = book::reflections();
        for sphere in &mut scene.spheres {
            sphere.color /= 255.0;
        }
        assert!(scene.warnings()[0].contains("from 0 to 255"));
        scene.spheres.push(Sphere {
            color: Vec3::new(2.0, 0.0, 0.0),
            ..scene.spheres[0]
        });
        assert!(scene.warnings().is_empty());
    }

    #[test]
    fn a_size_override_stretches_only_an_explicit_viewport() {
        let mut scene = book::reflections();
        let wide = RenderOverrides {
            width: Some(1200),
            ..RenderOverrides::default()
        };
        assert_eq!(
            wide.stretch_warning(&scene),
            None,
            "the viewport follows the image"
        );
        scene.camera.viewport = Some((1.0, 1.0));
        assert!(wide.stretch_warning(&scene).unwrap().contains("stretched"));
        let same_aspect = RenderOverrides {
            width: Some(300),
            height: Some(300),
            ..RenderOverrides::default()
        };
        assert_eq!(same_aspect.stretch_warning(&scene), None);
        assert_eq!(RenderOverrides::default().stretch_warning(&scene), None);
    }

    #[test]
    fn render_refuses_an_invalid_scene_instead_of_overflowing_the_stack() {
        let mut scene = book::reflections();
        scene.render.recursion_depth = 10_000_000;
        scene.render.width = 8;
        scene.render.height = 8;
        let options = crate::render::RenderOptions::default();
        let error = crate::render::render(&scene, &options).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("recursion_depth must be from 0 to 64"),
            "{error}"
        );
    }
}
