//! docs/scene-format.md stays true: every TOML block in it is a scene file that loads (with the
//! page's own PLY example as its sphere file), and the messages it quotes are the loader's.

use raypack::scene::{load, parse_scene};

const PAGE: &str = include_str!("../docs/scene-format.md");

/// The fenced blocks of `language`, in page order.
fn blocks(language: &str) -> Vec<&'static str> {
    let fence = format!("```{language}\n");
    PAGE.split(fence.as_str())
        .skip(1)
        .map(|rest| rest.split("```").next().unwrap())
        .collect()
}

#[test]
fn every_toml_block_is_a_scene_that_loads() {
    let dir = tempfile::tempdir().unwrap();
    let ply = blocks("text")
        .into_iter()
        .find(|block| block.starts_with("ply\n"))
        .expect("the page shows a PLY file");
    std::fs::write(dir.path().join("field.ply"), ply).unwrap();
    let toml = blocks("toml");
    assert!(toml.len() >= 4, "{} TOML blocks", toml.len());
    for (index, block) in toml.iter().enumerate() {
        let path = dir.path().join(format!("block-{index}.toml"));
        std::fs::write(&path, block).unwrap();
        let loaded = load(&path).unwrap_or_else(|error| panic!("block {index}: {error}\n{block}"));
        let scene = loaded.animation.scene();
        assert!(!scene.lights.is_empty(), "block {index} is a whole scene");
        if block.contains("[[sphere_files]]") {
            assert_eq!(scene.spheres.len(), 2, "the PLY example's two spheres");
        }
    }
}

#[test]
fn the_quoted_samples_message_is_the_loaders() {
    let error = parse_scene("[render]\nsamples = 0\n", "scene.toml").unwrap_err();
    let quoted = format!("raypack: {error}\n");
    assert!(
        blocks("text").contains(&quoted.as_str()),
        "the page does not quote {quoted:?}"
    );
}
