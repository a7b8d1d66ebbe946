//! The rasterizer: back-face culling, near-plane clipping, a z-buffer per pixel, then one shading
//! pass per pixel (Lambert under one directional light plus ambient; the table and background
//! textured procedurally). Rows are split into bands, one per thread; every pixel is computed
//! from its own coordinates (no incremental stepping across a band), so the image is the same
//! for any thread count.

use dexfly_core::{Look, Pose};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::Error;
use crate::camera::Camera;
use crate::scene::{Material, Scene, WorldTri, srgb_to_linear};
use crate::texture::factor;

/// How to render.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderOptions {
    /// Threads the image's rows are split over (1 = the caller's thread only).
    pub threads: usize,
    /// Samples per pixel side (1 = none; 2 = 4 samples a pixel, averaged in linear light).
    pub antialias: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            threads: 1,
            antialias: 1,
        }
    }
}

/// One camera image: 8-bit sRGB and depth in metres along the optical axis (0 where nothing
/// was hit, as depth cameras report), both row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// `width × height × 3` bytes, RGB.
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
}

/// A triangle on screen: pixel coordinates and 1/z of its corners.
#[derive(Debug, Clone, Copy)]
struct ScreenTri {
    x: [f32; 3],
    y: [f32; 3],
    iz: [f32; 3],
    /// Index into the world triangles (for shading).
    src: u32,
}

const NONE: u32 = u32::MAX;

/// Renders `scene` at the step whose frame poses are `frames`, in the environment `look`.
pub fn render(
    scene: &Scene,
    frames: &[Pose],
    look: &Look,
    camera: &Camera,
    opts: &RenderOptions,
) -> Result<Frame, Error> {
    if !(1..=4).contains(&opts.antialias) {
        return Err(Error::Options(format!(
            "antialias {} outside 1..=4",
            opts.antialias
        )));
    }
    let threads = opts.threads.clamp(1, 64);
    let cam_world = camera.world_pose(&scene.frame_pose(&camera.frame, frames)?);
    let world = scene.world_triangles(frames)?;
    let aa = opts.antialias;
    let (w, h) = (camera.width * aa, camera.height * aa);
    let intr = Intrinsics {
        fx: camera.fx * aa as f32,
        fy: camera.fy * aa as f32,
        cx: camera.cx * aa as f32,
        cy: camera.cy * aa as f32,
    };
    let screen = project(&world, &cam_world, &intr, camera.near);
    let shade = Shader::new(look, &cam_world, intr);

    let n = (w * h) as usize;
    let mut color = vec![[0f32; 3]; n];
    let mut depth = vec![0f32; n];
    let rows_per_band = (h as usize).div_ceil(threads);
    let band = |y0: usize, color: &mut [[f32; 3]], depth: &mut [f32]| {
        let rows = depth.len() / w as usize;
        let mut ids = vec![NONE; depth.len()];
        let mut zbuf = vec![f32::INFINITY; depth.len()];
        raster(&screen, w as usize, y0, rows, &mut zbuf, &mut ids);
        for (i, (&id, &z)) in ids.iter().zip(&zbuf).enumerate() {
            let (px, py) = (i % w as usize, y0 + i / w as usize);
            let tri = (id != NONE).then(|| &world[screen[id as usize].src as usize]);
            color[i] = shade.pixel(px as f32 + 0.5, py as f32 + 0.5, tri, z);
            depth[i] = if tri.is_some() { z } else { 0.0 };
        }
    };
    let band = &band;
    std::thread::scope(|s| {
        let chunk = rows_per_band * w as usize;
        let mut parts = color
            .chunks_mut(chunk)
            .zip(depth.chunks_mut(chunk))
            .enumerate();
        let first = parts.next();
        for (k, (c, d)) in parts {
            s.spawn(move || band(k * rows_per_band, c, d));
        }
        if let Some((_, (c, d))) = first {
            band(0, c, d);
        }
    });
    Ok(downsample(&color, &depth, camera.width, camera.height, aa))
}

#[derive(Debug, Clone, Copy)]
struct Intrinsics {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
}

/// World triangles → screen triangles facing the camera, clipped at `near`.
fn project(world: &[WorldTri], cam: &Isometry3<f32>, k: &Intrinsics, near: f32) -> Vec<ScreenTri> {
    let inv = cam.inverse();
    let eye = Point3::from(cam.translation.vector);
    let mut out = Vec::with_capacity(world.len() / 2);
    for (i, t) in world.iter().enumerate() {
        if t.n.dot(&(t.v[0] - eye)) >= 0.0 {
            continue;
        }
        let c = t.v.map(|p| inv * p);
        let mut poly = [Point3::origin(); 4];
        let mut m = 0;
        for j in 0..3 {
            let (a, b) = (c[j], c[(j + 1) % 3]);
            if a.z >= near {
                poly[m] = a;
                m += 1;
            }
            if (a.z >= near) != (b.z >= near) {
                let s = (near - a.z) / (b.z - a.z);
                poly[m] = a + (b - a) * s;
                m += 1;
            }
        }
        let put = |p: &Point3<f32>| (k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy, 1.0 / p.z);
        for f in 1..m.saturating_sub(1) {
            let q = [put(&poly[0]), put(&poly[f]), put(&poly[f + 1])];
            out.push(ScreenTri {
                x: q.map(|v| v.0),
                y: q.map(|v| v.1),
                iz: q.map(|v| v.2),
                src: i as u32,
            });
        }
    }
    out
}

/// Z-buffers the rows `y0 .. y0 + rows` of a `w`-wide image.
fn raster(tris: &[ScreenTri], w: usize, y0: usize, rows: usize, zbuf: &mut [f32], ids: &mut [u32]) {
    let (ylo, yhi) = (y0 as f32, (y0 + rows) as f32);
    for (id, t) in tris.iter().enumerate() {
        let area = edge(t.x[0], t.y[0], t.x[1], t.y[1], t.x[2], t.y[2]);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        let min_y = t.y.iter().copied().fold(f32::INFINITY, f32::min).max(ylo);
        let max_y =
            t.y.iter()
                .copied()
                .fold(f32::NEG_INFINITY, f32::max)
                .min(yhi);
        let min_x = t.x.iter().copied().fold(f32::INFINITY, f32::min).max(0.0);
        let max_x =
            t.x.iter()
                .copied()
                .fold(f32::NEG_INFINITY, f32::max)
                .min(w as f32);
        if min_y >= max_y || min_x >= max_x {
            continue;
        }
        let inv_area = 1.0 / area;
        let (r0, r1) = (
            (min_y - 0.5).ceil().max(ylo) as usize,
            (max_y - 0.5).floor() as usize,
        );
        let (c0, c1) = (
            (min_x - 0.5).ceil().max(0.0) as usize,
            (max_x - 0.5).floor() as usize,
        );
        for py in r0..=r1.min(y0 + rows - 1) {
            let sy = py as f32 + 0.5;
            for px in c0..=c1.min(w - 1) {
                let sx = px as f32 + 0.5;
                let b0 = edge(t.x[1], t.y[1], t.x[2], t.y[2], sx, sy) * inv_area;
                let b1 = edge(t.x[2], t.y[2], t.x[0], t.y[0], sx, sy) * inv_area;
                let b2 = edge(t.x[0], t.y[0], t.x[1], t.y[1], sx, sy) * inv_area;
                if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                    continue;
                }
                let z = 1.0 / (b0 * t.iz[0] + b1 * t.iz[1] + b2 * t.iz[2]);
                let k = (py - y0) * w + px;
                if z < zbuf[k] {
                    zbuf[k] = z;
                    ids[k] = id as u32;
                }
            }
        }
    }
}

fn edge(ax: f32, ay: f32, bx: f32, by: f32, px: f32, py: f32) -> f32 {
    (bx - ax) * (py - ay) - (by - ay) * (px - ax)
}

/// Per-pixel shading.
struct Shader<'a> {
    look: &'a Look,
    cam: Isometry3<f32>,
    k: Intrinsics,
    /// Unit vector toward the light.
    to_light: Vector3<f32>,
    /// Light colour × intensity, linear.
    light: Vector3<f32>,
    table: Vector3<f32>,
    background: Vector3<f32>,
}

impl<'a> Shader<'a> {
    fn new(look: &'a Look, cam: &Isometry3<f32>, k: Intrinsics) -> Self {
        let lin = |c: &[f32]| {
            Vector3::new(
                srgb_to_linear(c[0]),
                srgb_to_linear(c[1]),
                srgb_to_linear(c[2]),
            )
        };
        let d = Vector3::from(look.lighting.direction);
        Shader {
            look,
            cam: *cam,
            k,
            to_light: -d / d.norm().max(1e-9),
            light: Vector3::from(look.lighting.color) * look.lighting.intensity,
            table: lin(&look.table_color),
            background: lin(&look.background_color),
        }
    }

    /// Linear RGB of the pixel centre (`sx`, `sy`) showing `tri` at depth `z` (or nothing).
    fn pixel(&self, sx: f32, sy: f32, tri: Option<&WorldTri>, z: f32) -> [f32; 3] {
        let ray = Vector3::new(
            (sx - self.k.cx) / self.k.fx,
            (sy - self.k.cy) / self.k.fy,
            1.0,
        );
        let c = match tri {
            None => {
                let d = (self.cam.rotation * ray).normalize();
                let (az, el) = (d.y.atan2(d.x), d.z.clamp(-1.0, 1.0).asin());
                let f = factor(&self.look.background_texture, az, el);
                let a = self.look.ambient;
                self.background.component_mul(&self.light) * (f * (a + (1.0 - a) * 0.6))
            }
            Some(t) => {
                let albedo = match t.material {
                    Material::Solid => Vector3::from(t.color),
                    Material::Table => {
                        let p = self.cam * Point3::from(ray * z);
                        self.table * factor(&self.look.table_texture, p.x, p.y)
                    }
                };
                let lambert = t.n.dot(&self.to_light).max(0.0);
                let a = self.look.ambient;
                albedo.component_mul(&(self.light * ((1.0 - a) * lambert) + self.light.map(|_| a)))
            }
        };
        [c.x, c.y, c.z]
    }
}

fn linear_to_srgb8(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Averages `aa × aa` blocks (linear light) into the output size; depth is each block's first
/// sample.
fn downsample(color: &[[f32; 3]], depth: &[f32], w: u32, h: u32, aa: u32) -> Frame {
    let (w, h, aa) = (w as usize, h as usize, aa as usize);
    let mut rgb = Vec::with_capacity(w * h * 3);
    let mut out_depth = Vec::with_capacity(w * h);
    let inv = 1.0 / (aa * aa) as f32;
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0f32; 3];
            for dy in 0..aa {
                for dx in 0..aa {
                    let c = color[(y * aa + dy) * w * aa + x * aa + dx];
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                }
            }
            rgb.extend(sum.map(|v| linear_to_srgb8(v * inv)));
            out_depth.push(depth[(y * aa) * w * aa + x * aa]);
        }
    }
    Frame {
        width: w as u32,
        height: h as u32,
        rgb,
        depth: out_depth,
    }
}
