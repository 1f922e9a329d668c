//! Scenes written out as scene files: TOML (SCENES.md), with the spheres inline or in a PLY
//! sphere file. What is written loads back to exactly the same scene.

use glam::Vec3;

use super::{Light, Scene};

/// `scene` as TOML text under a `# comment` line. With `sphere_file`, the spheres are not
/// written: a `[[sphere_files]]` table names that path instead (write them there with
/// [`super::ply::write_spheres`]).
pub fn to_toml(scene: &Scene, comment: &str, sphere_file: Option<&str>) -> String {
    let render = &scene.render;
    let camera = &scene.camera;
    let mut text = format!("# {comment}\n\n[render]\n");
    text += &format!("width = {}\nheight = {}\n", render.width, render.height);
    text += &format!("background = {}\n", vector(render.background));
    text += &format!("recursion_depth = {}\n", render.recursion_depth);
    text += &format!(
        "shadows = {}\nepsilon = {}\n",
        render.shadows,
        real(render.epsilon)
    );
    text += &format!("samples = {}\n", render.samples);
    text += &format!("\n[camera]\nposition = {}\n", vector(camera.position));
    // Row-major, as the book writes matrices; glam's columns are the transpose's rows.
    let rows = camera
        .rotation
        .transpose()
        .to_cols_array_2d()
        .map(|row| list(&row));
    text += &format!("rotation = [{}]\n", rows.join(", "));
    if let Some((width, height)) = camera.viewport {
        text += &format!("viewport = {}\n", list(&[width, height]));
    }
    text += &format!("projection_plane = {}\n", real(camera.projection_plane));
    for light in &scene.lights {
        text += "\n[[lights]]\n";
        text += &match *light {
            Light::Ambient { intensity } => {
                format!("type = \"ambient\"\nintensity = {}\n", real(intensity))
            }
            Light::Point {
                intensity,
                position,
            } => format!(
                "type = \"point\"\nintensity = {}\nposition = {}\n",
                real(intensity),
                vector(position)
            ),
            Light::Directional {
                intensity,
                direction,
            } => format!(
                "type = \"directional\"\nintensity = {}\ndirection = {}\n",
                real(intensity),
                vector(direction)
            ),
        };
    }
    match sphere_file {
        Some(path) => {
            let path = toml::Value::String(path.to_owned());
            text += &format!("\n[[sphere_files]]\npath = {path}\n");
        }
        None => {
            for sphere in &scene.spheres {
                text += &format!(
                    "\n[[spheres]]\ncenter = {}\nradius = {}\ncolor = {}\n",
                    vector(sphere.center),
                    real(sphere.radius),
                    vector(sphere.color)
                );
                if let Some(specular) = sphere.specular {
                    text += &format!("specular = {}\n", real(specular));
                }
                if sphere.reflective != 0.0 {
                    text += &format!("reflective = {}\n", real(sphere.reflective));
                }
            }
        }
    }
    text
}

/// `value` in as few digits as read back to it: the loader reads a number to the nearest f64,
/// then to f32, and the shortest f32 digits survive that double rounding except in rare
/// halfway cases, where the exact f64 digits are written.
fn real(value: f32) -> String {
    let short = value.to_string();
    if short.parse::<f64>().map(|read| read as f32) == Ok(value) {
        short
    } else {
        f64::from(value).to_string()
    }
}

fn list(values: &[f32]) -> String {
    let items: Vec<String> = values.iter().map(|&value| real(value)).collect();
    format!("[{}]", items.join(", "))
}

fn vector(value: Vec3) -> String {
    list(&value.to_array())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{parse_scene, random};

    #[test]
    fn written_scenes_load_back_exactly() {
        for layout in [random::Layout::Random, random::Layout::Field] {
            let mut scene = layout.scene(3, 500, 64, 36, 2);
            scene.camera.viewport = Some((1.7, 0.9));
            let text = to_toml(&scene, "test", None);
            assert_eq!(parse_scene(&text, "written.toml").unwrap(), scene);
        }
    }

    #[test]
    fn reals_read_back_to_their_bits() {
        let mut rng = random::SplitMix64::new(11);
        for _ in 0..100_000 {
            let value = f32::from_bits(rng.next_u64() as u32);
            if value.is_finite() {
                let read = real(value).parse::<f64>().unwrap() as f32;
                assert_eq!(read.to_bits(), value.to_bits(), "{value}");
            }
        }
    }
}
