//! The rasterizer: each part's corners straight into the camera frame (parts outside the view
//! skipped whole), back-face culling, near-plane clipping, lighting per triangle, a z-buffer of
//! 1/z per pixel, then one shading pass per pixel (the flat-lit colour of its triangle; the
//! table and background textured procedurally) and sRGB encoding by table. Rows are split into
//! bands, one per thread; every pixel is computed from its own coordinates (no incremental
//! stepping across a band; a row's span only skips pixels that fail the per-pixel test), so the
//! image is the same for any thread count. The caller's thread memoises texture look-ups for a
//! camera that stays put (`Entry`), reusing one only where its inputs match bit for bit.

use std::sync::OnceLock;

use dexfly_core::{Look, Pose};
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use crate::Error;
use crate::camera::Camera;
use crate::scene::{Material, Scene, srgb_to_linear};
use crate::texture::{Pattern, ceil_i64, floor_i64};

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

/// A triangle on screen, ready to scan.
#[derive(Debug, Clone, Copy)]
struct ScreenTri {
    /// Barycentric weight of corner k at pixel centre (sx, sy):
    /// `ea[k] * (sx - ox[k]) + eb[k] * (sy - oy[k])` (the edge opposite k over the area).
    ea: [f32; 3],
    eb: [f32; 3],
    ox: [f32; 3],
    oy: [f32; 3],
    /// 1/z at the corners.
    iz: [f32; 3],
    /// Rows and columns (inclusive) of the pixel centres in the bounding box, inside the image.
    r0: u32,
    r1: u32,
    c0: u32,
    c1: u32,
}

/// How a screen triangle's pixels are coloured.
#[derive(Debug, Clone, Copy)]
struct Surface {
    /// Linear RGB under the light (Lambert plus ambient); the table's before its texture.
    lit: [f32; 3],
    /// `lit` in sRGB (what an untextured pixel without supersampling shows).
    rgb: [u8; 3],
    table: bool,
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
    let aa = opts.antialias as usize;
    let (ow, oh) = (camera.width as usize, camera.height as usize);
    let (w, h) = (ow * aa, oh * aa);
    let intr = Intrinsics {
        fx: camera.fx * aa as f32,
        fy: camera.fy * aa as f32,
        cx: camera.cx * aa as f32,
        cy: camera.cy * aa as f32,
    };
    let shade = Shader::new(look, &cam_world, intr);
    let srgb = srgb_table();
    let (tris, surf) = project(scene, frames, &cam_world, &intr, camera.near, w, h, &shade)?;
    let memo_key = MemoKey {
        w,
        h,
        table: shade.table_texture,
        background: shade.background_texture,
        camera: {
            let (q, t) = (cam_world.rotation.coords, cam_world.translation.vector);
            [
                q.x, q.y, q.z, q.w, t.x, t.y, t.z, intr.fx, intr.fy, intr.cx, intr.cy,
            ]
        },
    };

    let mut rgb = vec![0u8; ow * oh * 3];
    let mut depth = vec![0f32; ow * oh];
    let rows_per_band = oh.div_ceil(threads);
    // Output rows `oy0 ..`, from sample rows `oy0 * aa ..`; `memo`: the band's samples'.
    let band = |oy0: usize, rgb: &mut [u8], depth: &mut [f32], mut memo: Option<&mut [Entry]>| {
        let rows = depth.len() / ow;
        let (sy0, srows) = (oy0 * aa, rows * aa);
        let mut ids = vec![NONE; srows * w];
        let mut zbuf = vec![0f32; srows * w];
        raster(&tris, w, sy0, srows, &mut zbuf, &mut ids);
        let plain_bg = shade.background_texture.is_plain();
        let bg_rgb = shade.background.map(|c| srgb.encode(c));
        if aa == 1 {
            // One sample a pixel: untextured pixels take their surface's bytes.
            let rows = ids
                .chunks_exact(w)
                .zip(zbuf.chunks_exact(w))
                .zip(rgb.chunks_exact_mut(3 * w).zip(depth.chunks_exact_mut(w)));
            for (y, ((ids, zs), (rgb, depth))) in rows.enumerate() {
                let mut memo = memo.as_deref_mut().map(|m| &mut m[y * w..(y + 1) * w]);
                let px = ids.iter().zip(zs).zip(rgb.chunks_exact_mut(3));
                for (x, ((&id, &iz), rgb)) in px.enumerate() {
                    let c = match surf.get(id as usize) {
                        Some(s) if !s.table => s.rgb,
                        None if plain_bg => bg_rgb,
                        hit => {
                            let e = memo.as_deref_mut().map(|m| &mut m[x]);
                            let hit = hit.map(|s| (s, iz));
                            shade.textured(x, sy0 + y, hit, e).1
                        }
                    };
                    rgb.copy_from_slice(&c);
                }
                // Hit samples have 1/z > 0 (the z-buffer starts at 0); a loop of its own, so
                // that the divisions can share vector lanes.
                for (d, &iz) in depth.iter_mut().zip(zs) {
                    *d = if iz > 0.0 { 1.0 / iz } else { 0.0 };
                }
            }
            return;
        }
        let inv = 1.0 / (aa * aa) as f32;
        for y in 0..rows {
            for x in 0..ow {
                let mut sum = [0f32; 3];
                for dy in 0..aa {
                    for dx in 0..aa {
                        let (sx, sy) = (x * aa + dx, y * aa + dy);
                        let k = sy * w + sx;
                        let c = match surf.get(ids[k] as usize) {
                            Some(s) if !s.table => s.lit,
                            None if plain_bg => shade.background,
                            hit => {
                                let e = memo.as_deref_mut().map(|m| &mut m[k]);
                                let hit = hit.map(|s| (s, zbuf[k]));
                                let f = shade.textured(sx, sy0 + sy, hit, e).0;
                                hit.map_or(shade.background, |(s, _)| s.lit).map(|c| c * f)
                            }
                        };
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                    }
                }
                let o = y * ow + x;
                rgb[3 * o..3 * o + 3].copy_from_slice(&sum.map(|v| srgb.encode(v * inv)));
                // Depth: the block's first sample.
                let k = y * aa * w + x * aa;
                depth[o] = if ids[k] != NONE { 1.0 / zbuf[k] } else { 0.0 };
            }
        }
    };
    let band = &band;
    std::thread::scope(|s| {
        let mut parts = rgb
            .chunks_mut(rows_per_band * ow * 3)
            .zip(depth.chunks_mut(rows_per_band * ow))
            .enumerate();
        let first = parts.next();
        for (k, (c, d)) in parts {
            s.spawn(move || band(k * rows_per_band, c, d, None));
        }
        // The first band (rows from 0) runs on the caller's thread, with that thread's memo.
        if let Some((_, (c, d))) = first {
            if w * h <= MEMO_MAX_SAMPLES {
                MEMOS.with_borrow_mut(|m| band(0, c, d, Some(m.get(memo_key))));
            } else {
                band(0, c, d, None);
            }
        }
    });
    Ok(Frame {
        width: camera.width,
        height: camera.height,
        rgb,
        depth,
    })
}

/// What a textured sample (table or background) showed in an image drawn earlier on this
/// thread: a later image reuses it where it asks the same thing, bit for bit (a camera that
/// stays put sees the same table and background every step), so it is always what a fresh
/// evaluation gives.
#[derive(Debug, Clone, Copy)]
struct Entry {
    /// The table's 1/z at the sample (bits; with the memo's camera and sample, the point),
    /// [`BACKGROUND`] or [`UNSET`].
    at: u32,
    /// The linear colour (bits) the texture modulated: the table face's lit colour or the
    /// background's.
    lit: [u32; 3],
    /// The texture factor there, and `lit × factor` in sRGB.
    f: f32,
    rgb: [u8; 3],
}

/// Two NaNs' bits, which no visible sample's 1/z is.
const UNSET: u32 = u32::MAX;
const BACKGROUND: u32 = u32::MAX - 1;

/// What a memo is for (its entries check the rest): the sample grid, the patterns, the camera
/// (pose and intrinsics), so that the view ray of each sample is fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MemoKey {
    w: usize,
    h: usize,
    table: Pattern,
    background: Pattern,
    camera: [f32; 11],
}

struct Memo {
    key: MemoKey,
    /// One per sample, row-major.
    entries: Vec<Entry>,
}

/// Memos kept per thread, most recently used first (a few cameras drawn in turn, such as a
/// task's head camera and two wrist cameras, keep theirs), and the largest image memoised (24
/// bytes a sample: 1.2 MB a memo at 224², at most 4.8 MB).
const MEMO_SLOTS: usize = 4;
const MEMO_MAX_SAMPLES: usize = 448 * 448;

thread_local! {
    static MEMOS: std::cell::RefCell<Memos> = const { std::cell::RefCell::new(Memos(Vec::new())) };
}

struct Memos(Vec<Memo>);

impl Memos {
    /// The entries for `key`: kept, or the least recently used memo cleared for it.
    fn get(&mut self, key: MemoKey) -> &mut [Entry] {
        let i = match self.0.iter().position(|m| m.key == key) {
            Some(i) => i,
            None => {
                if self.0.len() < MEMO_SLOTS {
                    self.0.push(Memo {
                        key,
                        entries: Vec::new(),
                    });
                }
                let i = self.0.len() - 1;
                let m = &mut self.0[i];
                m.key = key;
                m.entries.clear();
                m.entries.resize(
                    key.w * key.h,
                    Entry {
                        at: UNSET,
                        lit: [0; 3],
                        f: 0.0,
                        rgb: [0; 3],
                    },
                );
                i
            }
        };
        self.0[..=i].rotate_right(1);
        &mut self.0[0].entries
    }
}

#[derive(Debug, Clone, Copy)]
struct Intrinsics {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
}

impl Intrinsics {
    /// Pixel coordinates and 1/z of a point in the camera frame.
    fn put(&self, p: &Point3<f32>) -> [f32; 3] {
        [
            self.fx * p.x / p.z + self.cx,
            self.fy * p.y / p.z + self.cy,
            1.0 / p.z,
        ]
    }
}

/// The view's four side planes (through the optical centre; unit inward normals).
struct Frustum([Vector3<f32>; 4]);

impl Frustum {
    fn new(k: &Intrinsics, w: usize, h: usize) -> Frustum {
        // The image spans x/z in xl..xr and y/z in yt..yb.
        let (xl, xr) = (-k.cx / k.fx, (w as f32 - k.cx) / k.fx);
        let (yt, yb) = (-k.cy / k.fy, (h as f32 - k.cy) / k.fy);
        Frustum(
            [
                Vector3::new(1.0, 0.0, -xl),
                Vector3::new(-1.0, 0.0, xr),
                Vector3::new(0.0, 1.0, -yt),
                Vector3::new(0.0, -1.0, yb),
            ]
            .map(|n| n.normalize()),
        )
    }

    /// Whether a sphere (camera frame) may show in front of `near`; conservative.
    fn may_see(&self, c: &Point3<f32>, r: f32, near: f32) -> bool {
        let r = r * 1.001 + 1e-4;
        c.z + r >= near && self.0.iter().all(|n| n.dot(&c.coords) >= -r)
    }
}

/// The scene's triangles that face the camera, in front of `near`, on a `w` × `h` image: on
/// screen and with their lit colour.
fn project(
    scene: &Scene,
    frames: &[Pose],
    cam: &Isometry3<f32>,
    k: &Intrinsics,
    near: f32,
    w: usize,
    h: usize,
    shade: &Shader,
) -> Result<(Vec<ScreenTri>, Vec<Surface>), Error> {
    let view = cam.inverse();
    let frustum = Frustum::new(k, w, h);
    let srgb = srgb_table();
    let mut tris = Vec::with_capacity(scene.triangles() / 2);
    let mut surf = Vec::with_capacity(scene.triangles() / 2);
    let (mut cv, mut sv) = (Vec::new(), Vec::new());
    for (part, world) in scene.placed(frames)? {
        let to_cam = view * world;
        let m: Matrix3<f32> = *to_cam.rotation.to_rotation_matrix().matrix();
        let t = to_cam.translation.vector;
        if part.tris.is_empty()
            || !frustum.may_see(&Point3::from(m * part.centre.coords + t), part.radius, near)
        {
            continue;
        }
        cv.clear();
        cv.extend(part.verts.iter().map(|p| Point3::from(m * p.coords + t)));
        sv.clear();
        sv.extend(cv.iter().map(|p| k.put(p)));
        let (albedo, table) = match part.material {
            Material::Solid => (Vector3::from(part.color), false),
            Material::Table => (shade.table, true),
        };
        for (tri, n) in part.tris.iter().zip(&part.normals) {
            let [a, b, c] = tri.map(|i| i as usize);
            let n = m * n;
            if n.dot(&cv[a].coords) >= 0.0 {
                continue;
            }
            // Lit only once on screen (most small triangles hold no pixel centre).
            let surface = || {
                let lit = shade.lit(&albedo, &n);
                Surface {
                    lit,
                    rgb: lit.map(|c| srgb.encode(c)),
                    table,
                }
            };
            if cv[a].z >= near && cv[b].z >= near && cv[c].z >= near {
                if let Some(st) = setup([sv[a], sv[b], sv[c]], w, h) {
                    tris.push(st);
                    surf.push(surface());
                }
                continue;
            }
            // Partly behind the near plane: clip, then fan.
            let c = [cv[a], cv[b], cv[c]];
            let mut poly = [Point3::origin(); 4];
            let mut len = 0;
            for j in 0..3 {
                let (a, b) = (c[j], c[(j + 1) % 3]);
                if a.z >= near {
                    poly[len] = a;
                    len += 1;
                }
                if (a.z >= near) != (b.z >= near) {
                    let s = (near - a.z) / (b.z - a.z);
                    poly[len] = a + (b - a) * s;
                    len += 1;
                }
            }
            for f in 1..len.saturating_sub(1) {
                let q = [k.put(&poly[0]), k.put(&poly[f]), k.put(&poly[f + 1])];
                if let Some(st) = setup(q, w, h) {
                    tris.push(st);
                    surf.push(surface());
                }
            }
        }
    }
    Ok((tris, surf))
}

/// A screen triangle from its corners (pixel x, y, 1/z), if it holds a pixel centre's
/// bounding box on the `w` × `h` image.
fn setup(p: [[f32; 3]; 3], w: usize, h: usize) -> Option<ScreenTri> {
    let (x, y) = (p.map(|v| v[0]), p.map(|v| v[1]));
    let area = edge(x[0], y[0], x[1], y[1], x[2], y[2]);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let lo = |v: [f32; 3]| v[0].min(v[1]).min(v[2]);
    let hi = |v: [f32; 3]| v[0].max(v[1]).max(v[2]);
    let r0 = ceil_i64(lo(y) - 0.5).max(0);
    let r1 = floor_i64(hi(y) - 0.5).min(h as i64 - 1);
    let c0 = ceil_i64(lo(x) - 0.5).max(0);
    let c1 = floor_i64(hi(x) - 0.5).min(w as i64 - 1);
    if r0 > r1 || c0 > c1 {
        return None;
    }
    let inv = 1.0 / area;
    let mut t = ScreenTri {
        ea: [0.0; 3],
        eb: [0.0; 3],
        ox: [0.0; 3],
        oy: [0.0; 3],
        iz: p.map(|v| v[2]),
        r0: r0 as u32,
        r1: r1 as u32,
        c0: c0 as u32,
        c1: c1 as u32,
    };
    for k in 0..3 {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        t.ea[k] = -(y[b] - y[a]) * inv;
        t.eb[k] = (x[b] - x[a]) * inv;
        t.ox[k] = x[a];
        t.oy[k] = y[a];
    }
    Some(t)
}

/// Z-buffers (1/z, larger is nearer; 0 = empty) the sample rows `y0 .. y0 + rows` of a
/// `w`-wide image.
fn raster(tris: &[ScreenTri], w: usize, y0: usize, rows: usize, zbuf: &mut [f32], ids: &mut [u32]) {
    if rows == 0 {
        return;
    }
    let ylast = y0 + rows - 1;
    for (id, t) in tris.iter().enumerate() {
        let (r0, r1) = ((t.r0 as usize).max(y0), (t.r1 as usize).min(ylast));
        let (c0, c1) = (t.c0 as i64, t.c1 as i64);
        // Wide triangles: narrow each row to the span the edges allow, with a margin; the
        // per-pixel test below decides, so this only skips pixels that fail it.
        let narrow = c1 - c0 >= 8;
        if r0 > r1 {
            continue;
        }
        for py in r0..=r1 {
            let sy = py as f32 + 0.5;
            let r = [0, 1, 2].map(|k| t.eb[k] * (sy - t.oy[k]));
            let (mut lo, mut hi) = (c0, c1);
            if narrow {
                for k in 0..3 {
                    let a = t.ea[k];
                    if a > 0.0 {
                        lo = lo.max((t.ox[k] - r[k] / a - 0.5) as i64 - 2);
                    } else if a < 0.0 {
                        hi = hi.min((t.ox[k] - r[k] / a - 0.5) as i64 + 2);
                    } else if r[k] < 0.0 || r[k].is_nan() {
                        hi = lo - 1;
                    }
                }
                if lo > hi {
                    continue;
                }
            }
            let (lo, hi) = (lo as usize, hi as usize);
            let row = (py - y0) * w;
            let zrow = &mut zbuf[row + lo..=row + hi];
            let irow = &mut ids[row + lo..=row + hi];
            let (ea, ox, tz, id) = (t.ea, t.ox, t.iz, id as u32);
            // The 1/z at pixel centre `sx` if the pixel is inside, else 0 (never nearer).
            let cover = |sx: f32| {
                let b0 = ea[0] * (sx - ox[0]) + r[0];
                let b1 = ea[1] * (sx - ox[1]) + r[1];
                let b2 = ea[2] * (sx - ox[2]) + r[2];
                let iz = b0 * tz[0] + b1 * tz[1] + b2 * tz[2];
                let inside = (b0 >= 0.0) & (b1 >= 0.0) & (b2 >= 0.0);
                if inside { iz } else { 0.0 }
            };
            // Four pixels at a time, branch-free, so that the compiler can use vector lanes.
            let x0 = lo as i32 as f32 + 0.5;
            let mut zs = zrow.chunks_exact_mut(4);
            let mut is = irow.chunks_exact_mut(4);
            let mut x = x0;
            for (z, i) in zs.by_ref().zip(is.by_ref()) {
                let iz: [f32; 4] = std::array::from_fn(|l| cover(x + l as f32));
                for l in 0..4 {
                    let near = iz[l] > z[l];
                    z[l] = if near { iz[l] } else { z[l] };
                    i[l] = if near { id } else { i[l] };
                }
                x += 4.0;
            }
            for (z, i) in zs.into_remainder().iter_mut().zip(is.into_remainder()) {
                let iz = cover(x);
                if iz > *z {
                    *z = iz;
                    *i = id;
                }
                x += 1.0;
            }
        }
    }
}

fn edge(ax: f32, ay: f32, bx: f32, by: f32, px: f32, py: f32) -> f32 {
    (bx - ax) * (py - ay) - (by - ay) * (px - ax)
}

/// Lighting and per-pixel shading.
struct Shader {
    /// Camera → world rotation and the camera's position.
    rot: Matrix3<f32>,
    eye: Vector3<f32>,
    k: Intrinsics,
    /// Unit vector toward the light, in the camera frame.
    to_light: Vector3<f32>,
    /// Light colour × intensity, linear.
    light: Vector3<f32>,
    ambient: f32,
    /// Linear albedo.
    table: Vector3<f32>,
    table_texture: Pattern,
    background_texture: Pattern,
    /// The background under the light, before its texture.
    background: [f32; 3],
}

impl Shader {
    fn new(look: &Look, cam: &Isometry3<f32>, k: Intrinsics) -> Self {
        let lin = |c: &[f32]| {
            Vector3::new(
                srgb_to_linear(c[0]),
                srgb_to_linear(c[1]),
                srgb_to_linear(c[2]),
            )
        };
        let d = Vector3::from(look.lighting.direction);
        let to_light = -d / d.norm().max(1e-9);
        let light = Vector3::from(look.lighting.color) * look.lighting.intensity;
        let a = look.ambient;
        let bg = lin(&look.background_color).component_mul(&light) * (a + (1.0 - a) * 0.6);
        Shader {
            rot: *cam.rotation.to_rotation_matrix().matrix(),
            eye: cam.translation.vector,
            k,
            to_light: cam.rotation.inverse_transform_vector(&to_light),
            light,
            ambient: a,
            table: lin(&look.table_color),
            table_texture: Pattern::new(&look.table_texture),
            background_texture: Pattern::new(&look.background_texture),
            background: [bg.x, bg.y, bg.z],
        }
    }

    /// `albedo` lit on a face with unit normal `n` (camera frame): Lambert plus ambient.
    fn lit(&self, albedo: &Vector3<f32>, n: &Vector3<f32>) -> [f32; 3] {
        let lambert = n.dot(&self.to_light).max(0.0);
        let a = self.ambient;
        let c = albedo.component_mul(&(self.light * ((1.0 - a) * lambert) + self.light.map(|_| a)));
        [c.x, c.y, c.z]
    }

    /// The texture factor at sample (`x`, `y`) (its centre at +0.5), which shows the table
    /// (`hit`: the face and 1/z there) or the background, and the sample's sRGB bytes; through
    /// `memo`, the sample's entry in a memo made for this camera, if given.
    #[inline]
    fn textured(
        &self,
        x: usize,
        y: usize,
        hit: Option<(&Surface, f32)>,
        memo: Option<&mut Entry>,
    ) -> (f32, [u8; 3]) {
        let (at, lit) = match hit {
            Some((s, iz)) => (iz.to_bits(), &s.lit),
            None => (BACKGROUND, &self.background),
        };
        let known = memo.as_deref().filter(|e| e.at == at);
        if let Some(e) = known
            && (0..3).all(|k| e.lit[k] == lit[k].to_bits())
        {
            return (e.f, e.rgb);
        }
        let f = match (known, hit) {
            (Some(e), _) => e.f,
            (None, Some((_, iz))) => self.table_factor(x, y, iz),
            (None, None) => self.background_factor(x, y),
        };
        let srgb = srgb_table();
        let rgb = lit.map(|c| srgb.encode(c * f));
        if let Some(e) = memo {
            *e = Entry {
                at,
                lit: lit.map(f32::to_bits),
                f,
                rgb,
            };
        }
        (f, rgb)
    }

    /// The view ray through sample (`x`, `y`), world frame, at depth 1.
    fn ray(&self, x: usize, y: usize) -> Vector3<f32> {
        let ray = Vector3::new(
            (x as f32 + 0.5 - self.k.cx) / self.k.fx,
            (y as f32 + 0.5 - self.k.cy) / self.k.fy,
            1.0,
        );
        self.rot * ray
    }

    /// The table texture at the point sample (`x`, `y`) sees at 1/z = `iz`.
    fn table_factor(&self, x: usize, y: usize, iz: f32) -> f32 {
        let p = self.ray(x, y) * (1.0 / iz) + self.eye;
        self.table_texture.factor(p.x, p.y)
    }

    /// The background texture over the view direction of sample (`x`, `y`): azimuth,
    /// elevation.
    fn background_factor(&self, x: usize, y: usize) -> f32 {
        let d = self.ray(x, y).normalize();
        let (az, el) = (d.y.atan2(d.x), d.z.clamp(-1.0, 1.0).asin());
        self.background_texture.factor(az, el)
    }
}

/// Linear → 8-bit sRGB by table, giving exactly the bytes of the formula (`encode_exact`):
/// a coarse table on the linear value gives a lower bound, and the code's thresholds (found
/// once by bisection on the formula) step it up.
struct SrgbTable {
    /// Code of `i / COARSE`.
    coarse: Vec<u8>,
    /// `thresholds[k]`: the least linear value with code `k` or more (`[256]` = ∞).
    thresholds: [f32; 257],
}

const COARSE: usize = 4096;

fn srgb_table() -> &'static SrgbTable {
    static TABLE: OnceLock<SrgbTable> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut thresholds = [f32::INFINITY; 257];
        thresholds[0] = 0.0;
        for (k, t) in thresholds.iter_mut().enumerate().take(256).skip(1) {
            // Non-negative floats order like their bits.
            let (mut lo, mut hi) = (0u32, 1f32.to_bits());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if usize::from(encode_exact(f32::from_bits(mid))) >= k {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            *t = f32::from_bits(hi);
        }
        let coarse: Vec<u8> = (0..=COARSE)
            .map(|i| encode_exact(i as f32 / COARSE as f32))
            .collect();
        // `encode` steps up at most once: no bin holds two thresholds.
        assert!(coarse.windows(2).all(|b| b[1] - b[0] <= 1));
        SrgbTable { coarse, thresholds }
    })
}

impl SrgbTable {
    #[inline]
    fn encode(&self, c: f32) -> u8 {
        let c = c.clamp(0.0, 1.0);
        // Exact: COARSE is a power of two. NaN gives 0, as the formula does.
        let k = self.coarse[(c * COARSE as f32) as i32 as usize];
        // A bin is narrower than a code step (checked when the table is built).
        k + u8::from(c >= self.thresholds[usize::from(k) + 1])
    }
}

/// The sRGB curve, 8 bits.
fn encode_exact(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_srgb_table_gives_the_formula_s_bytes() {
        let t = srgb_table();
        for i in 0..=(1u32 << 20) {
            let c = i as f32 / (1u32 << 20) as f32;
            assert_eq!(t.encode(c), encode_exact(c), "{c}");
        }
        for c in [-1.0, 2.0, f32::NAN, f32::INFINITY, 1e-30] {
            assert_eq!(t.encode(c), encode_exact(c), "{c}");
        }
        for k in 1..256 {
            let b = t.thresholds[k];
            assert_eq!(usize::from(encode_exact(b)), k);
            assert_eq!(
                usize::from(encode_exact(f32::from_bits(b.to_bits() - 1))),
                k - 1
            );
        }
    }
}
