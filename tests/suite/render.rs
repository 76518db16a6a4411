//! The renderer, checked on its images: the body covers a plausible area, a cut shows two
//! regions of different piece colours, a selected particle shows the selection colour.

use crate::common;

use std::collections::HashMap;

use glam::{Vec2, Vec3};
use springcut::experiment::sweep_blade;
use springcut::render::{Image, Renderer, View, default_camera};
use springcut::{CutMode, Scene, Simulation};

const SIZE: [u32; 2] = [320, 240];

fn gpu_sim(scene: &Scene) -> Option<Simulation> {
    let ctx = common::gpu()?;
    Some(Simulation::builder().context(ctx).build(scene).unwrap())
}

fn render(sim: &Simulation, room: bool) -> (Image, View) {
    let mut renderer = Renderer::for_simulation(sim, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let view = View { room, ..View::particles(default_camera(sim).unwrap(), SIZE) };
    (renderer.render_image(sim, &view).unwrap(), view)
}

/// Pixels that are not the background (the most common colour).
fn body_pixels(img: &Image) -> Vec<(u32, u32, [u8; 4])> {
    let mut counts: HashMap<[u8; 4], usize> = HashMap::new();
    for y in 0..img.height {
        for x in 0..img.width {
            *counts.entry(img.pixel(x, y)).or_default() += 1;
        }
    }
    let background = counts.into_iter().max_by_key(|&(_, n)| n).unwrap().0;
    let mut out = Vec::new();
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.pixel(x, y);
            if p != background {
                out.push((x, y, p));
            }
        }
    }
    out
}

#[test]
fn the_body_covers_a_plausible_area() {
    let scene = common::scene("cube-drop.toml");
    let Some(sim) = gpu_sim(&scene) else { return };
    let (img, view) = render(&sim, false);
    let body = body_pixels(&img);
    // The projected bounding box of the lattice (corners ± a particle radius).
    let viewport = Vec2::new(SIZE[0] as f32, SIZE[1] as f32);
    let p = sim.positions().unwrap();
    let (lo, hi) = p.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), q| (a.min(*q), b.max(*q)));
    let corners: Vec<Vec2> = (0..8)
        .map(|i| Vec3::new([lo.x, hi.x][i & 1], [lo.y, hi.y][(i >> 1) & 1], [lo.z, hi.z][(i >> 2) & 1]))
        .map(|c| view.camera.project(c, viewport).unwrap())
        .collect();
    let (min, max) = corners.iter().fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(a, b), c| (a.min(*c), b.max(*c)));
    let box_area = (max - min).x * (max - min).y;
    let fraction = body.len() as f32 / box_area;
    // A cube's silhouette fills roughly half to all of its projected box.
    assert!(fraction > 0.4 && fraction < 1.15, "{} body pixels for a {box_area} px² box ({fraction})", body.len());
    // And every body pixel lies inside that box, give or take a particle radius.
    let margin = 0.08 * viewport.x;
    assert!(body.iter().all(|&(x, y, _)| {
        let q = Vec2::new(x as f32, y as f32);
        q.cmpge(min - margin).all() && q.cmple(max + margin).all()
    }));
}

#[test]
fn after_the_demo_cut_two_regions_show_different_piece_colours() {
    let scene = common::scene("cut-demo.toml");
    let Some(mut sim) = gpu_sim(&scene) else { return };
    let mut blade = scene.blades[0];
    sweep_blade(&mut sim, &mut blade, CutMode::Swept, None).unwrap();
    let (img, _) = render(&sim, false);
    // Group body pixels by hue family: the two pieces' colours differ, shading only scales them.
    let body = body_pixels(&img);
    let hue = |p: [u8; 4]| {
        let (r, g, b) = (p[0] as f32, p[1] as f32, p[2] as f32);
        let s = r + g + b + 1.0;
        ((r / s * 8.0) as u32, (b / s * 8.0) as u32)
    };
    let mut groups: HashMap<(u32, u32), Vec<(u32, u32)>> = HashMap::new();
    for &(x, y, p) in &body {
        groups.entry(hue(p)).or_default().push((x, y));
    }
    let mut big: Vec<_> = groups.values().filter(|g| g.len() * 8 > body.len()).collect();
    big.sort_by_key(|g| std::cmp::Reverse(g.len()));
    assert!(big.len() >= 2, "expected two piece colours, found {} large colour groups", big.len());
    let centre = |g: &Vec<(u32, u32)>| {
        g.iter().fold(Vec2::ZERO, |a, &(x, y)| a + Vec2::new(x as f32, y as f32)) / g.len() as f32
    };
    let (a, b) = (centre(big[0]), centre(big[1]));
    assert!(a.distance(b) > 0.05 * SIZE[0] as f32, "the two colours overlap: {a} vs {b}");
    img.save_png(std::env::temp_dir().join("springcut-cut-demo-test.png")).unwrap();
}

#[test]
fn a_selected_particle_shows_the_selection_colour() {
    let scene = common::scene("cube-drop.toml");
    let Some(mut sim) = gpu_sim(&scene) else { return };
    let cam = default_camera(&sim).unwrap();
    let viewport = Vec2::new(SIZE[0] as f32, SIZE[1] as f32);
    // The particle nearest the camera, at the top front corner.
    let hit = sim.pick(&cam.ray(viewport / 2.0, viewport)).unwrap().expect("the centre ray hits the cube");
    sim.toggle_selected(hit.particle).unwrap();
    let (img, view) = render(&sim, true);
    let centre = view.camera.project(sim.positions().unwrap()[hit.particle as usize], viewport).unwrap();
    let p = img.pixel(centre.x as u32, centre.y as u32);
    // Magenta, shaded: red and blue high, green low; no piece colour looks like this.
    assert!(p[0] > 90 && p[2] > 90 && p[1] < 40, "pixel {p:?} at {centre}");
}

/// Mean colour of the body pixels.
fn mean_colour(img: &Image) -> [f32; 3] {
    let body = body_pixels(img);
    let mut sum = [0.0f32; 3];
    for (_, _, p) in &body {
        for c in 0..3 {
            sum[c] += p[c] as f32;
        }
    }
    sum.map(|s| s / body.len() as f32)
}

#[test]
fn strain_colours_go_from_blue_at_rest_to_red_when_stretched() {
    let scene = common::scene("cube-drop.toml");
    let Some(mut sim) = gpu_sim(&scene) else { return };
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let view = View { strain: true, room: false, ..View::particles(default_camera(&sim).unwrap(), SIZE) };
    let rest = mean_colour(&renderer.render_image(&sim, &view).unwrap());
    assert!(rest[2] > rest[0] && rest[2] > rest[1], "unstrained should be blue: {rest:?}");
    // Stretch the cube by 15 % about its centre: every link is 15 % long.
    let c = sim.centroid().unwrap();
    let stretched: Vec<Vec3> = sim.positions().unwrap().iter().map(|p| c + (*p - c) * 1.15).collect();
    sim.set_positions(&stretched).unwrap();
    let hot = mean_colour(&renderer.render_image(&sim, &view).unwrap());
    assert!(hot[0] > hot[1] && hot[0] > hot[2], "15 % strain should be red: {hot:?}");
}

#[test]
fn springs_show_between_the_particles() {
    let scene = common::scene("cube-drop.toml");
    let Some(sim) = gpu_sim(&scene) else { return };
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let plain = View { room: false, ..View::particles(default_camera(&sim).unwrap(), SIZE) };
    let with_springs = View { springs: true, ..plain.clone() };
    let a = renderer.render_image(&sim, &plain).unwrap();
    let b = renderer.render_image(&sim, &with_springs).unwrap();
    let changed = a.rgba.chunks(4).zip(b.rgba.chunks(4)).filter(|(p, q)| p != q).count();
    assert!(changed > 200, "springs changed only {changed} pixels");
}
