//! Spheres given as columns of numbers, one array per field, the way numpy or a simulation
//! holds them: checked as `[[spheres]]` and sphere files are ([`mod@super::load`]), each bad
//! value named by its array and index.
//!
//! ```
//! use raypack::scene::columns::{Numbers, SphereColumns};
//!
//! let mut spheres = Vec::new();
//! let columns = SphereColumns {
//!     centers: Numbers::F64(&[0.0, -1.0, 3.0, 2.0, 0.0, 4.0]),
//!     radii: Numbers::F32(&[1.0, 1.0]),
//!     colors: Numbers::U8(&[255, 0, 0, 0, 0, 255]),
//!     specular: None,
//!     reflective: Some(Numbers::F32(&[0.2, 0.3])),
//! };
//! columns.append_to(&mut spheres)?;
//! assert_eq!(spheres[1].reflective, 0.3);
//! assert_eq!(spheres[1].specular, None);
//!
//! let bad = SphereColumns {
//!     radii: Numbers::F32(&[1.0, -1.0]),
//!     ..columns
//! };
//! let error = bad.append_to(&mut spheres).unwrap_err();
//! assert_eq!(error.to_string(), "<arrays>: radii[1] must be > 0, got -1");
//! // Nothing of a refused call is kept.
//! assert_eq!(spheres.len(), 2);
//! # Ok::<(), raypack::SceneError>(())
//! ```

use glam::Vec3;

use super::load::{sphere_number, Rule, CHANNEL, RADIUS, REFLECTIVE, SPECULAR};
use super::{Sphere, MAX_SPHERES};
use crate::error::SceneError;

/// How messages name spheres that came as arrays (the file of their [`SceneError`]).
pub const ARRAYS: &str = "<arrays>";

/// One array of numbers, in any of the types arrays of spheres come in.
#[derive(Debug, Clone, Copy)]
pub enum Numbers<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
    /// Colours as 8-bit channels.
    U8(&'a [u8]),
}

impl Numbers<'_> {
    pub fn len(&self) -> usize {
        match self {
            Numbers::F32(numbers) => numbers.len(),
            Numbers::F64(numbers) => numbers.len(),
            Numbers::U8(numbers) => numbers.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    fn get(&self, index: usize) -> f64 {
        match self {
            Numbers::F32(numbers) => f64::from(numbers[index]),
            Numbers::F64(numbers) => numbers[index],
            Numbers::U8(numbers) => f64::from(numbers[index]),
        }
    }

    /// Number `index` as the array holds it, for messages.
    fn show(&self, index: usize) -> String {
        match self {
            Numbers::F32(numbers) => numbers[index].to_string(),
            Numbers::F64(numbers) => numbers[index].to_string(),
            Numbers::U8(numbers) => numbers[index].to_string(),
        }
    }
}

/// The fields of some spheres, an array each; the number of radii is the number of spheres.
#[derive(Debug, Clone, Copy)]
pub struct SphereColumns<'a> {
    /// `x, y, z` of each sphere in turn (an `(N, 3)` array, row-major).
    pub centers: Numbers<'a>,
    /// One a sphere, each > 0.
    pub radii: Numbers<'a>,
    /// `r, g, b` of each sphere in turn, each from 0 to 255.
    pub colors: Numbers<'a>,
    /// Phong exponents, -1 for matte; `None`: every sphere matte.
    pub specular: Option<Numbers<'a>>,
    /// From 0 (none) to 1 (a perfect mirror); `None`: none reflects.
    pub reflective: Option<Numbers<'a>>,
}

impl SphereColumns<'_> {
    /// The number of spheres.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// Appends the spheres to `spheres`, in order, or refuses them all with the first bad
    /// value, sphere by sphere and field by field (`<arrays>: centers[4, 2] must be a finite
    /// number ...`, `radii[17] must be > 0, got -1`); so are arrays whose lengths do not fit
    /// the number of radii, and more spheres than [`MAX_SPHERES`] with those already there.
    pub fn append_to(&self, spheres: &mut Vec<Sphere>) -> Result<(), SceneError> {
        let count = self.len();
        let columns = [
            ("centers", Some(self.centers), 3),
            ("colors", Some(self.colors), 3),
            ("specular", self.specular, 1),
            ("reflective", self.reflective, 1),
        ];
        for (name, column, per_sphere) in columns {
            if let Some(column) = column.filter(|column| column.len() != count * per_sphere) {
                let message = format!(
                    "must hold {per_sphere} numbers a sphere for the {count} spheres of radii, {} in all, got {}",
                    count * per_sphere,
                    column.len()
                );
                return Err(refuse(name.to_owned(), message));
            }
        }
        let room = MAX_SPHERES - spheres.len().min(MAX_SPHERES);
        if count > room {
            let message = format!(
                "must hold at most {room} spheres, which with the scene's {} make the cap of {MAX_SPHERES}, got {count}",
                spheres.len()
            );
            return Err(refuse("radii".to_owned(), message));
        }
        spheres.try_reserve_exact(count).map_err(|_| {
            refuse(
                "radii".to_owned(),
                format!("cannot have memory for {count} more spheres"),
            )
        })?;
        let before = spheres.len();
        for index in 0..count {
            match self.sphere(index) {
                Ok(sphere) => spheres.push(sphere),
                Err(error) => {
                    spheres.truncate(before);
                    return Err(error);
                }
            }
        }
        Ok(())
    }

    /// Sphere `index`, each of its numbers checked.
    #[inline]
    fn sphere(&self, index: usize) -> Result<Sphere, SceneError> {
        let vector = |name: &'static str, numbers: Numbers, rule: Option<&Rule>| {
            let mut vector = [0.0; 3];
            for (axis, slot) in vector.iter_mut().enumerate() {
                let at = 3 * index + axis;
                *slot = checked(numbers, at, rule, || format!("{name}[{index}, {axis}]"))?;
            }
            Ok::<_, SceneError>(Vec3::from_array(vector))
        };
        let scalar = |name: &'static str, numbers: Numbers, rule: &Rule| {
            checked(numbers, index, Some(rule), || format!("{name}[{index}]"))
        };
        let center = vector("centers", self.centers, None)?;
        let radius = scalar("radii", self.radii, &RADIUS)?;
        let color = vector("colors", self.colors, Some(&CHANNEL))?;
        let specular = match self.specular {
            Some(numbers) => scalar("specular", numbers, &SPECULAR)?,
            None => Sphere::MATTE,
        };
        let reflective = match self.reflective {
            Some(numbers) => scalar("reflective", numbers, &REFLECTIVE)?,
            None => 0.0,
        };
        Ok(Sphere {
            center,
            radius,
            color,
            specular: Sphere::specular_from_book(specular),
            reflective,
        })
    }
}

/// Number `at` of `numbers` as a sphere keeps it, or the error under the key `key()` (only
/// formatted then, so that millions of valid spheres allocate nothing).
#[inline]
fn checked(
    numbers: Numbers,
    at: usize,
    rule: Option<&Rule>,
    key: impl FnOnce() -> String,
) -> Result<f32, SceneError> {
    sphere_number(numbers.get(at), rule)
        .map_err(|rule| refuse(key(), format!("{rule}, got {}", numbers.show(at))))
}

fn refuse(key: String, message: String) -> SceneError {
    SceneError {
        file: ARRAYS.to_owned(),
        location: None,
        key: Some(key),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::book;

    /// The book scene's spheres as arrays of several types (colours as `f32`, so that they can
    /// be set out of range).
    struct Arrays {
        centers: Vec<f64>,
        radii: Vec<f32>,
        colors: Vec<f32>,
        specular: Vec<f32>,
        reflective: Vec<f64>,
    }

    impl Arrays {
        fn book() -> Arrays {
            let spheres = book::reflections().spheres;
            let each = |field: fn(&Sphere) -> Vec<f32>| spheres.iter().flat_map(field).collect();
            Arrays {
                centers: spheres
                    .iter()
                    .flat_map(|s| s.center.to_array().map(f64::from))
                    .collect(),
                radii: each(|s| vec![s.radius]),
                colors: each(|s| s.color.to_array().to_vec()),
                specular: each(|s| vec![s.book_specular()]),
                reflective: spheres.iter().map(|s| f64::from(s.reflective)).collect(),
            }
        }

        fn columns(&self) -> SphereColumns<'_> {
            SphereColumns {
                centers: Numbers::F64(&self.centers),
                radii: Numbers::F32(&self.radii),
                colors: Numbers::F32(&self.colors),
                specular: Some(Numbers::F32(&self.specular)),
                reflective: Some(Numbers::F64(&self.reflective)),
            }
        }

        /// The message refusing these arrays, after a sphere that stays the only one.
        fn refused(&self) -> String {
            let mut spheres = vec![book::reflections().spheres[0]];
            let error = self.columns().append_to(&mut spheres).unwrap_err();
            assert_eq!(spheres.len(), 1, "{error}");
            error.to_string()
        }
    }

    #[test]
    fn columns_of_the_book_scene_give_back_its_spheres() {
        let arrays = Arrays::book();
        let mut spheres = Vec::new();
        arrays.columns().append_to(&mut spheres).unwrap();
        assert_eq!(spheres, book::reflections().spheres);
        // Colours as 8-bit channels, the other columns left out: their defaults.
        let channels: Vec<u8> = arrays.colors.iter().map(|&c| c as u8).collect();
        let mut plain = Vec::new();
        SphereColumns {
            colors: Numbers::U8(&channels),
            specular: None,
            reflective: None,
            ..arrays.columns()
        }
        .append_to(&mut plain)
        .unwrap();
        for (plain, sphere) in plain.iter().zip(&spheres) {
            assert_eq!(plain.color, sphere.color);
            assert_eq!((plain.specular, plain.reflective), (None, 0.0));
        }
    }

    #[test]
    fn each_bad_value_is_named_by_its_array_and_index_and_nothing_is_added() {
        let mut arrays = Arrays::book();
        arrays.centers[5] = f64::NAN;
        let error = arrays.refused();
        assert!(
            error.starts_with("<arrays>: centers[1, 2] must be a finite number"),
            "{error}"
        );
        assert!(error.ends_with("got NaN"), "{error}");
        arrays.centers[5] = 1e39;
        let error = arrays.refused();
        assert!(error.contains("centers[1, 2] must be a finite"), "{error}");
        arrays.centers[5] = 4.0;
        arrays.radii[2] = -1.0;
        assert_eq!(arrays.refused(), "<arrays>: radii[2] must be > 0, got -1");
        arrays.radii[2] = 1.0;
        arrays.colors[10] = 256.0;
        assert_eq!(
            arrays.refused(),
            "<arrays>: colors[3, 1] must be from 0 to 255, got 256"
        );
        arrays.colors[10] = 255.0;
        arrays.specular[0] = -2.0;
        assert_eq!(
            arrays.refused(),
            "<arrays>: specular[0] must be -1 (matte) or a number >= 0, got -2"
        );
        arrays.specular[0] = 500.0;
        arrays.reflective[3] = 1.5;
        assert_eq!(
            arrays.refused(),
            "<arrays>: reflective[3] must be from 0 to 1, got 1.5"
        );
        arrays.reflective[3] = 0.5;
        arrays.centers.truncate(9);
        assert_eq!(
            arrays.refused(),
            "<arrays>: centers must hold 3 numbers a sphere for the 4 spheres of radii, 12 in all, got 9"
        );
    }
}
