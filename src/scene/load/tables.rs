//! The tables of the format and the keys each takes, as serde reads them (unknown keys
//! refused, every value kept as written), and the sections of a scene file that both passes
//! hand to the checker.

use serde::Deserialize;
use toml::Spanned;

use super::spanned::{Field, Table, TableArray};

/// The tables of the format, each with its keys: serde reads them in the located pass, and
/// each table's `field` finds a key's slot for the fast pass (`fast.rs`).
macro_rules! key_tables {
    ($($(#[doc = $doc:literal])* $name:ident { $($field:ident: $key:literal),* $(,)? })*) => {$(
        $(#[doc = $doc])*
        #[derive(Deserialize, Default)]
        #[serde(deny_unknown_fields)]
        pub(super) struct $name {
            $(#[serde(rename = $key)] pub(super) $field: Field,)*
        }

        impl $name {
            /// The slot of `key`, or `None` for a key this table does not take.
            pub(super) fn field(&mut self, key: &str) -> Option<&mut Field> {
                match key {
                    $($key => Some(&mut self.$field),)*
                    _ => None,
                }
            }
        }
    )*};
}

key_tables! {
    RenderTable {
        width: "width",
        height: "height",
        background: "background",
        recursion_depth: "recursion_depth",
        shadows: "shadows",
        epsilon: "epsilon",
        samples: "samples",
    }
    CameraTable {
        position: "position",
        rotation: "rotation",
        viewport: "viewport",
        projection_plane: "projection_plane",
        look_at: "look_at",
        up: "up",
    }
    SphereTable {
        name: "name",
        center: "center",
        radius: "radius",
        color: "color",
        specular: "specular",
        reflective: "reflective",
    }
    /// `[[sphere_files]]`: a PLY file of spheres, relative to the scene file.
    SphereFileTable {
        path: "path",
    }
    LightTable {
        kind: "type",
        intensity: "intensity",
        position: "position",
        direction: "direction",
    }
    /// A camera keyframe: the `[camera]` keys that can move.
    CameraKeyTable {
        frame: "frame",
        position: "position",
        rotation: "rotation",
        look_at: "look_at",
        up: "up",
    }
    /// A sphere keyframe: the sphere's `name`, then the `[[spheres]]` keys that can change.
    SphereKeyTable {
        name: "name",
        frame: "frame",
        center: "center",
        radius: "radius",
        color: "color",
        reflective: "reflective",
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SceneTable {
    pub(super) render: Option<Table<RenderTable>>,
    pub(super) camera: Option<Table<CameraTable>>,
    pub(super) spheres: Option<TableArray<SphereTable>>,
    pub(super) lights: Option<TableArray<LightTable>>,
    pub(super) sphere_files: Option<TableArray<SphereFileTable>>,
    pub(super) animation: Option<Spanned<Table<AnimationTable>>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct AnimationTable {
    pub(super) frames: Field,
    pub(super) camera: Option<TableArray<CameraKeyTable>>,
    pub(super) spheres: Option<TableArray<SphereKeyTable>>,
}

/// Everything but `[[spheres]]`, which each pass reads its own way.
pub(super) struct Sections {
    pub(super) render: RenderTable,
    pub(super) camera: CameraTable,
    pub(super) sphere_files: Vec<Spanned<Table<SphereFileTable>>>,
    pub(super) lights: Vec<Spanned<Table<LightTable>>>,
    pub(super) animation: Option<Spanned<Table<AnimationTable>>>,
}
