//! Packet traversal of camera rays: [`PACKET_SIZE`] (16) rays at once through a 4-wide BVH.
//!
//! The renderer traces the samples of one pixel 16 at a time (at the default 16 spp, all of
//! them in one packet); they leave the same pixel through
//! different points of the 2 mm stop and converge at the focus plane, so they visit almost the
//! same nodes. [`PacketBvh`] is a 4-wide BVH (child boxes stored per axis, leaves referencing a
//! leaf-ordered triangle array), collapsed from an obvhs binary BVH built once with the scene.
//! [`Accel::closest_f32_packet`] tests each node's children against all rays at once and descends
//! where any ray hits, nearest child first; each ray keeps its own closest distance.
//!
//! Every per-ray loop runs over exactly [`PACKET_SIZE`] lanes (the lane vectors
//! [`lcdepth_simd::Vf`], [`lcdepth_simd::Vi`], [`lcdepth_simd::Vm`]) with selects instead of
//! branches, so LLVM turns it into 256-bit operations (two per 16 lanes) when it is compiled inside
//! [`lcdepth_simd::run`]'s AVX2 function (everything here is `#[inline(always)]`). The
//! arithmetic is the same on both paths (no fused multiply-adds), so both give the same bits.
//!
//! Per ray the hit is the one [`Accel::closest_f32`] finds: the same f32 Möller–Trumbore
//! operations in the same order (bit-identical t and barycentrics for the same triangle),
//! closest t with a strict comparison. Where two triangles give exactly the same t the one with
//! the lower leaf-order index wins, so the result is a function of the ray alone (not of the
//! other rays of the packet, nor of the visiting order).

// Lane loops index several arrays by the lane on purpose (that is the form LLVM vectorises).
#![allow(clippy::needless_range_loop)]

use crate::bvh::{Accel, Hit32};
use crate::scene::Triangle;
use lcdepth_simd::{Vf, Vi, Vm};
use obvhs::{
    BvhBuildParams,
    bvh2::{Bvh2, builder::build_bvh2_from_tris},
};
use std::time::Duration;

/// Rays per packet (the samples of one pixel at the default 16 spp).
pub const PACKET_SIZE: usize = 16;

/// One value per ray of a packet.
pub type PerRay<T> = [T; PACKET_SIZE];

/// [`PACKET_SIZE`] f32 lanes (two 256-bit registers with AVX2).
type F = Vf<PACKET_SIZE>;

/// Most triangles per leaf (at most 4: the count is stored in 2 bits).
const LEAF_MAX: u32 = 4;

/// Stack entries kept on the call stack (with 4 spare ones: a node writes all four child slots);
/// deeper trees use a heap stack. A 4-wide tree needs at most 3 entries per level: 35 for a
/// 500 000-triangle mesh; only degenerate geometry (e.g. triangles at exponentially growing
/// distances) needs more.
const STACK: usize = 64;

/// Slack of the box test's far distance: the slab distances are rounded twice (subtraction,
/// multiplication by the rounded inverse), and 1 + 2γ₃ (γ₃ = 3u/(1 − 3u), u = 2⁻²⁴) bounds the
/// relative error of the comparison, so a box that the exact ray touches is never culled
/// (Ize 2013, "Robust BVH ray traversal"). 1 + 4ε is slightly larger than 1 + 2γ₃.
const BOX_SLACK: f32 = 1.0 + 4.0 * f32::EPSILON;

/// The closest hits of a packet of [`PACKET_SIZE`] rays ([`Accel::closest_f32_packet`]), one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PacketHits {
    /// Index of the hit triangle in the scene's order; `u32::MAX` where the ray hits nothing.
    pub triangle: [u32; PACKET_SIZE],
    /// Ray parameter of the hit (distance along the unit direction, m); +∞ on a miss.
    pub t: [f32; PACKET_SIZE],
    /// Barycentric coordinate of the hit (weight of vertex 1); 0 on a miss.
    pub b1: [f32; PACKET_SIZE],
    /// Barycentric coordinate of the hit (weight of vertex 2); 0 on a miss.
    pub b2: [f32; PACKET_SIZE],
}

impl PacketHits {
    /// Every lane a miss.
    pub const MISS: Self = Self {
        triangle: [u32::MAX; PACKET_SIZE],
        t: [f32::INFINITY; PACKET_SIZE],
        b1: [0.0; PACKET_SIZE],
        b2: [0.0; PACKET_SIZE],
    };

    /// Lane `k` as a single hit (`None` on a miss), as [`Accel::closest_f32`] returns it.
    #[inline(always)]
    pub fn lane(&self, k: usize) -> Option<Hit32> {
        (self.triangle[k] != u32::MAX).then(|| Hit32 {
            triangle: self.triangle[k],
            t: self.t[k],
            b1: self.b1[k],
            b2: self.b2[k],
        })
    }
}

/// A node with up to four children: their boxes per axis (`lo[axis][child]`) and references.
#[derive(Debug, Clone, Copy)]
struct Node4 {
    lo: [[f32; 4]; 3],
    hi: [[f32; 4]; 3],
    /// Children: an inner node's index, or [`LEAF`] | first triangle (leaf order) << 2 |
    /// (triangle count − 1).
    child: [u32; 4],
    /// Number of children (2..=4; 1 only for a root that is a single leaf).
    len: u32,
}

impl Node4 {
    const EMPTY: Self = Self {
        lo: [[f32::INFINITY; 4]; 3],
        hi: [[f32::NEG_INFINITY; 4]; 3],
        child: [0; 4],
        len: 0,
    };
}

/// The 4-wide BVH of [`Accel::closest_f32_packet`], built once per scene from the same triangles
/// as the [`Accel`]'s CWBVH.
#[derive(Debug, Clone, Default)]
pub struct PacketBvh {
    /// Node 0 is the root; empty for an empty scene.
    nodes: Vec<Node4>,
    /// Leaf-order triangles for f32 Möller–Trumbore: vertex 0 and the edges to vertices 1, 2
    /// (`[v0, e1, e2]` by component), computed as [`Accel`] computes them.
    tris: Vec<[f32; 9]>,
    /// Scene index of each leaf-order triangle.
    order: Vec<u32>,
    /// Most stack entries a traversal can need.
    stack_need: usize,
}

/// Flag of a leaf reference in [`Node4::child`] and [`Entry`].
const LEAF: u32 = 1 << 31;

/// Most triangles the leaf references can address.
const MAX_TRIANGLES: usize = 1 << 29;

/// A pending node or leaf (a [`Node4::child`] reference), with the nearest entry distance of
/// the rays that hit its box.
#[derive(Debug, Clone, Copy)]
struct Entry {
    child: u32,
    key: f32,
}

impl Entry {
    const ZERO: Self = Self { child: 0, key: 0.0 };
}

/// Box of points, per axis.
#[derive(Clone, Copy)]
struct Bounds {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Bounds {
    const EMPTY: Self = Self {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    fn add_point(&mut self, p: [f32; 3]) {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(p[a]);
            self.hi[a] = self.hi[a].max(p[a]);
        }
    }

    fn add(&mut self, b: &Bounds) {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(b.lo[a]);
            self.hi[a] = self.hi[a].max(b.hi[a]);
        }
    }
}

/// Half the surface area of a binary node's box (the collapse opens the largest child first).
fn half_area(b2: &Bvh2, node: usize) -> f32 {
    b2.nodes[node].aabb().half_area()
}

impl PacketBvh {
    /// Builds the tree: an obvhs binary BVH ("medium" preset, at most 4 triangles per leaf),
    /// collapsed into 4-wide nodes by opening the child with the largest surface area until a
    /// node has four children. Boxes are recomputed from the scene's vertices.
    ///
    /// # Panics
    /// With more than 2²⁹ triangles (the leaf references' range; such a scene would need
    /// tens of GB).
    pub fn build(triangles: &[Triangle]) -> Self {
        if triangles.is_empty() {
            return Self::default();
        }
        assert!(
            triangles.len() <= MAX_TRIANGLES,
            "packet BVH: {} triangles, at most 2^29",
            triangles.len()
        );
        let tris = crate::bvh::bvh_triangles(triangles);
        let params = BvhBuildParams {
            max_prims_per_leaf: LEAF_MAX,
            ..BvhBuildParams::medium_build()
        };
        let b2 = build_bvh2_from_tris(&tris, params, &mut Duration::default());
        let mut out = Self {
            nodes: Vec::new(),
            tris: Vec::with_capacity(triangles.len()),
            order: Vec::with_capacity(triangles.len()),
            stack_need: 0,
        };
        let root = &b2.nodes[0];
        let need = if root.is_leaf() {
            // A single leaf: a root with one child.
            let mut node = Node4::EMPTY;
            let b = out.leaf(&b2, triangles, 0, &mut node, 0);
            for a in 0..3 {
                node.lo[a][0] = b.lo[a];
                node.hi[a][0] = b.hi[a];
            }
            node.len = 1;
            out.nodes.push(node);
            1
        } else {
            out.collapse(&b2, triangles, 0).1
        };
        // The root entry itself, then what its subtree pushes.
        out.stack_need = need + 1;
        out
    }

    /// Appends the triangles of binary leaf `leaf` and makes them child `c` of `node`.
    fn leaf(
        &mut self,
        b2: &Bvh2,
        triangles: &[Triangle],
        leaf: usize,
        node: &mut Node4,
        c: usize,
    ) -> Bounds {
        let n = &b2.nodes[leaf];
        node.child[c] = LEAF | (self.tris.len() as u32) << 2 | (n.prim_count - 1);
        let mut b = Bounds::EMPTY;
        let first = n.first_index as usize;
        for &i in &b2.primitive_indices[first..first + n.prim_count as usize] {
            let p = triangles[i as usize].p;
            // The same f32 operations as the CWBVH path's `Tri32`.
            let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
            self.tris
                .push([p[0].x, p[0].y, p[0].z, e1.x, e1.y, e1.z, e2.x, e2.y, e2.z]);
            self.order.push(i);
            for v in p {
                b.add_point(v.to_array());
            }
        }
        b
    }

    /// Collapses binary inner node `inner` and its descendants; returns the new node's bounds
    /// and the most stack entries its traversal pushes (with itself popped).
    fn collapse(&mut self, b2: &Bvh2, triangles: &[Triangle], inner: usize) -> (Bounds, usize) {
        let f = b2.nodes[inner].first_index as usize;
        let mut kids = vec![f, f + 1];
        while kids.len() < 4 {
            let open = kids
                .iter()
                .enumerate()
                .filter(|&(_, &k)| !b2.nodes[k].is_leaf())
                .max_by(|a, b| half_area(b2, *a.1).total_cmp(&half_area(b2, *b.1)));
            let Some((i, &k)) = open else { break };
            let f = b2.nodes[k].first_index as usize;
            kids[i] = f;
            kids.insert(i + 1, f + 1);
        }
        let me = self.nodes.len();
        self.nodes.push(Node4::EMPTY);
        let mut node = Node4::EMPTY;
        node.len = kids.len() as u32;
        let mut all = Bounds::EMPTY;
        let mut deepest = 0;
        for (c, &k) in kids.iter().enumerate() {
            let b = if b2.nodes[k].is_leaf() {
                self.leaf(b2, triangles, k, &mut node, c)
            } else {
                node.child[c] = self.nodes.len() as u32;
                let (b, need) = self.collapse(b2, triangles, k);
                deepest = deepest.max(need);
                b
            };
            for a in 0..3 {
                node.lo[a][c] = b.lo[a];
                node.hi[a][c] = b.hi[a];
            }
            all.add(&b);
        }
        self.nodes[me] = node;
        // All children pushed; the nearest is popped and the others wait below its subtree.
        let n = kids.len();
        (all, n.max(n - 1 + deepest))
    }

    /// Number of 4-wide nodes (0 for an empty scene).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Most stack entries a traversal can need (a heap stack is used above 60).
    pub fn stack_need(&self) -> usize {
        self.stack_need
    }

    /// Whether the tree holds no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Closest hits of [`PACKET_SIZE`] rays, `o` and `d` by component (`o[axis][lane]`), `d` unit length;
    /// see [`Accel::closest_f32_packet`].
    #[inline(always)]
    pub fn closest_packet(
        &self,
        o: &[[f32; PACKET_SIZE]; 3],
        d: &[[f32; PACKET_SIZE]; 3],
    ) -> PacketHits {
        if self.nodes.is_empty() {
            return PacketHits::MISS;
        }
        let o = [Vf(o[0]), Vf(o[1]), Vf(o[2])];
        let d = [Vf(d[0]), Vf(d[1]), Vf(d[2])];
        // Inverse directions: ±∞ for a zero component. The slab test never forms min/max of
        // its two distances (it picks the near and far planes by the sign of the inverse), so
        // the NaN of 0·∞ (origin exactly on a slab plane, direction parallel to it) only
        // appears as a distance that the comparisons ignore: that slab then does not constrain
        // the ray, which is right for a ray inside the closed slab.
        let one = Vf::splat(1.0);
        let inv = [one / d[0], one / d[1], one / d[2]];
        let zero = Vf::splat(0.0);
        let negative = [inv[0].lt(zero), inv[1].lt(zero), inv[2].lt(zero)];
        // Whether each axis has the same direction sign in every lane (camera packets mostly
        // do): then the near and far planes are chosen once per box, not per lane.
        let uniform = negative.iter().all(|n| !n.any() || n.all());
        let neg = [negative[0].all(), negative[1].all(), negative[2].all()];
        let rays = Rays { o, d, inv, neg };
        let mut on_stack = [Entry::ZERO; STACK];
        let mut on_heap = Vec::new();
        let stack: &mut [Entry] = if self.stack_need + 4 <= STACK {
            &mut on_stack
        } else {
            on_heap.resize(self.stack_need + 4, Entry::ZERO);
            &mut on_heap
        };
        if uniform {
            self.traverse::<false>(&rays, stack)
        } else {
            self.traverse::<true>(&rays, stack)
        }
    }

    /// The traversal; `MIXED`: some axis has directions of both signs.
    #[inline(always)]
    fn traverse<const MIXED: bool>(&self, rays: &Rays, stack: &mut [Entry]) -> PacketHits {
        let mut best = Best {
            t: Vf::splat(f32::INFINITY),
            index: Vi([i32::MAX; PACKET_SIZE]),
            b1: Vf::splat(0.0),
            b2: Vf::splat(0.0),
        };
        let mut tmax_any = f32::INFINITY;
        stack[0] = Entry::ZERO;
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let e = stack[sp];
            if e.key > tmax_any * BOX_SLACK {
                // Every ray has found something nearer than this box.
                continue;
            }
            if e.child & LEAF == 0 {
                let node = &self.nodes[e.child as usize];
                // Entry distances of the lanes that hit each child (+∞: miss). Stored by an
                // opaque index, so that each child's test is one lane-vector computation ending
                // in a store (and is vectorised over the lanes, not across the children).
                let mut near = [[f32::INFINITY; PACKET_SIZE]; 4];
                let mut hits = 0u32;
                for c in 0..node.len as usize {
                    let c = std::hint::black_box(c);
                    let lo = [node.lo[0][c], node.lo[1][c], node.lo[2][c]];
                    let hi = [node.hi[0][c], node.hi[1][c], node.hi[2][c]];
                    let (t, any) = slab_test::<MIXED>(&lo, &hi, rays, best.t);
                    near[c] = t.0;
                    hits |= u32::from(any) << c;
                }
                // Children hit by some ray, sorted by decreasing entry distance.
                let mut hit = [Entry::ZERO; 4];
                let mut nh = 0;
                for c in 0..node.len as usize {
                    if hits & (1 << c) != 0 {
                        let key = Vf(near[c]).reduce_min();
                        let mut j = nh;
                        while j > 0 && hit[j - 1].key < key {
                            hit[j] = hit[j - 1];
                            j -= 1;
                        }
                        hit[j] = Entry {
                            child: node.child[c],
                            key,
                        };
                        nh += 1;
                    }
                }
                // All four slots are written (the stack has room), `nh` of them count.
                for (slot, h) in stack[sp..sp + 4].iter_mut().zip(&hit) {
                    *slot = *h;
                }
                sp += nh;
            } else {
                let first = ((e.child & !LEAF) >> 2) as usize;
                let count = (e.child & 3) as usize + 1;
                for (i, tri) in self.tris[first..first + count].iter().enumerate() {
                    intersect(tri, (first + i) as i32, rays, &mut best);
                }
                tmax_any = best.t.reduce_max();
            }
        }
        // Without branches per lane (hits and misses mix at silhouettes): a miss has t = +∞
        // and barycentrics 0 already, and looks up triangle 0 before the select.
        let mut triangle = [0u32; PACKET_SIZE];
        for k in 0..PACKET_SIZE {
            let miss = best.index.0[k] == i32::MAX;
            let i = if miss { 0 } else { best.index.0[k] as usize };
            triangle[k] = if miss { u32::MAX } else { self.order[i] };
        }
        PacketHits {
            triangle,
            t: best.t.0,
            b1: best.b1.0,
            b2: best.b2.0,
        }
    }
}

/// A packet: origins, directions and inverse directions by axis, and for a packet whose
/// lanes agree in direction sign per axis, whether that sign is negative.
struct Rays {
    o: [F; 3],
    d: [F; 3],
    inv: [F; 3],
    neg: [bool; 3],
}

/// Each lane's closest hit so far: t (+∞: none), leaf-order index, barycentrics.
struct Best {
    t: F,
    index: Vi<PACKET_SIZE>,
    b1: F,
    b2: F,
}

/// Slab test of box `lo..hi` against the packet with per-lane `tmax`: per lane the entry
/// distance (≥ 0) if the lane hits it, else +∞; and whether any lane hits it. The near plane of an axis is the
/// low one for a positive inverse direction, else the high one: chosen per lane if `MIXED`,
/// else once for all lanes (`rays.neg`). Both give the same distances.
#[inline(always)]
fn slab_test<const MIXED: bool>(lo: &[f32; 3], hi: &[f32; 3], rays: &Rays, tmax: F) -> (F, bool) {
    let mut tn = Vf::splat(0.0);
    let mut tf = tmax;
    for a in 0..3 {
        let (o, inv) = (rays.o[a], rays.inv[a]);
        let (t0, t1) = if MIXED {
            let tl = (Vf::splat(lo[a]) - o) * inv;
            let th = (Vf::splat(hi[a]) - o) * inv;
            let n = inv.lt(Vf::splat(0.0));
            (n.select(th, tl), n.select(tl, th))
        } else {
            let (near, far) = if rays.neg[a] {
                (hi[a], lo[a])
            } else {
                (lo[a], hi[a])
            };
            ((Vf::splat(near) - o) * inv, (Vf::splat(far) - o) * inv)
        };
        // A NaN distance (see `closest_packet`) leaves tn and tf as they are.
        tn = t0.max_or(tn);
        tf = t1.min_or(tf);
    }
    let slack = tf * Vf::splat(BOX_SLACK);
    let hit = tn.cmp(slack, |n, f| n <= f);
    (hit.select(tn, Vf::splat(f32::INFINITY)), hit.any())
}

/// Möller–Trumbore of leaf-order triangle `idx` against the packet, in the operation order of
/// `Accel::closest_f32` (glam's `cross` and `dot`): updates each lane's closest hit where this
/// one is nearer, or equally near with a lower index.
#[inline(always)]
fn intersect(tri: &[f32; 9], idx: i32, rays: &Rays, best: &mut Best) {
    let c = |i: usize| Vf::splat(tri[i]);
    let (v0x, v0y, v0z) = (c(0), c(1), c(2));
    let (e1x, e1y, e1z) = (c(3), c(4), c(5));
    let (e2x, e2y, e2z) = (c(6), c(7), c(8));
    let [dx, dy, dz] = rays.d;
    let [ox, oy, oz] = rays.o;
    // pv = d × e2
    let pvx = dy * e2z - dz * e2y;
    let pvy = dz * e2x - dx * e2z;
    let pvz = dx * e2y - dy * e2x;
    let det = (e1x * pvx + e1y * pvy) + e1z * pvz;
    let inv = Vf::splat(1.0) / det;
    let (sx, sy, sz) = (ox - v0x, oy - v0y, oz - v0z);
    let b1 = ((sx * pvx + sy * pvy) + sz * pvz) * inv;
    let zero = Vf::splat(0.0);
    // Where no lane has 0 ≤ b1 ≤ 1, no lane can hit the triangle (`ok` below needs b1 ≥ 0,
    // b2 ≥ 0 and b1 + b2 ≤ 1, hence b1 ≤ 1: rounding is monotone) and the rest is not
    // computed: many packets that pass a leaf's box miss one of its triangles.
    let b1_in = b1
        .cmp(zero, |x, y| x >= y)
        .and(b1.cmp(Vf::splat(1.0), |x, y| x <= y));
    if !b1_in.any() {
        return;
    }
    // q = s × e1
    let qx = sy * e1z - sz * e1y;
    let qy = sz * e1x - sx * e1z;
    let qz = sx * e1y - sy * e1x;
    let b2 = ((dx * qx + dy * qy) + dz * qz) * inv;
    let t = ((e2x * qx + e2y * qy) + e2z * qz) * inv;
    let mut lower = [0i32; PACKET_SIZE];
    for k in 0..PACKET_SIZE {
        lower[k] = -i32::from(idx < best.index.0[k]);
    }
    let nearer = t.lt(best.t).or(t.cmp(best.t, |x, y| x == y).and(Vm(lower)));
    // (b1 ≤ 1 in `b1_in` removes no hit, see above.)
    let ok = det
        .cmp(zero, |x, y| x != y)
        .and(b1_in)
        .and(b2.cmp(zero, |x, y| x >= y))
        .and((b1 + b2).cmp(Vf::splat(1.0), |x, y| x <= y))
        .and(t.cmp(zero, |x, y| x > y))
        .and(nearer);
    best.t = ok.select(t, best.t);
    best.index = ok.select_i(Vi([idx; PACKET_SIZE]), best.index);
    best.b1 = ok.select(b1, best.b1);
    best.b2 = ok.select(b2, best.b2);
}

impl Accel {
    /// Closest hits with `0 < t` of [`PACKET_SIZE`] rays at once, origins `o` and unit directions `d` by
    /// component (`o[axis][lane]`): per lane the hit [`Accel::closest_f32`] returns for that
    /// ray (same triangle, bit-identical t and barycentrics), except that where two triangles
    /// give exactly the same t the one first in leaf order wins, and that rays with direction
    /// components exactly zero are traced exactly (the CWBVH path misses some of those, see
    /// the tests). Fastest for coherent rays (the samples of one pixel); any rays are allowed.
    /// No heap allocation (except for degenerate trees needing more than 60 stack entries).
    #[inline(always)]
    pub fn closest_f32_packet(
        &self,
        o: &[[f32; PACKET_SIZE]; 3],
        d: &[[f32; PACKET_SIZE]; 3],
    ) -> PacketHits {
        self.packet().closest_packet(o, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn heap_stack_gives_the_same_hits() {
        // A grid of small triangles; the same packets with the stack on the heap (as for a
        // tree deeper than `STACK` allows) must give the same bits.
        let tris: Vec<Triangle> = (0..40 * 40)
            .map(|i| {
                let (x, y) = ((i % 40) as f32 * 0.025, (i / 40) as f32 * 0.025);
                let z = 1.0 + 0.3 * x * y;
                Triangle {
                    p: [
                        Vec3::new(x, y, z),
                        Vec3::new(x + 0.03, y, z + 0.01),
                        Vec3::new(x, y + 0.03, z - 0.01),
                    ],
                }
            })
            .collect();
        let bvh = PacketBvh::build(&tris);
        assert!(bvh.stack_need() + 4 <= STACK);
        let mut deep = bvh.clone();
        deep.stack_need = 10 * STACK;
        let mut hits = 0;
        for p in 0..64 {
            let mut o = [[0.0f32; PACKET_SIZE]; 3];
            let mut d = [[0.0f32; PACKET_SIZE]; 3];
            for k in 0..PACKET_SIZE {
                let i = (p * PACKET_SIZE + k) as f32;
                o[0][k] = 0.5 + 0.01 * (i * 0.37).sin();
                o[1][k] = 0.5 + 0.01 * (i * 0.73).cos();
                let dir =
                    Vec3::new(0.4 * (i * 0.11).sin(), 0.4 * (i * 0.17).cos(), 1.0).normalize();
                (d[0][k], d[1][k], d[2][k]) = (dir.x, dir.y, dir.z);
            }
            let a = bvh.closest_packet(&o, &d);
            let b = deep.closest_packet(&o, &d);
            assert_eq!(a.triangle, b.triangle);
            assert_eq!(a.t.map(f32::to_bits), b.t.map(f32::to_bits));
            assert_eq!(a.b1.map(f32::to_bits), b.b1.map(f32::to_bits));
            assert_eq!(a.b2.map(f32::to_bits), b.b2.map(f32::to_bits));
            hits += a.triangle.iter().filter(|&&t| t != u32::MAX).count();
        }
        assert!(hits > 200, "{hits} hits: not a useful test set");
    }

    #[test]
    fn stack_bound_covers_the_collapsed_tree() {
        // The bound from the build against the depth of the tree: every level pushes at most
        // 3 entries that wait (plus the 4 slots a node writes).
        let tris: Vec<Triangle> = (0..5000)
            .map(|i| {
                let c = Vec3::new((i % 17) as f32, (i % 23) as f32, (i % 29) as f32) * 0.1;
                Triangle {
                    p: [c, c + Vec3::X * 0.05, c + Vec3::Y * 0.05],
                }
            })
            .collect();
        let bvh = PacketBvh::build(&tris);
        fn depth(b: &PacketBvh, n: usize) -> usize {
            let node = &b.nodes[n];
            1 + (0..node.len as usize)
                .filter(|&c| node.child[c] & LEAF == 0)
                .map(|c| depth(b, node.child[c] as usize))
                .max()
                .unwrap_or(0)
        }
        let levels = depth(&bvh, 0);
        assert!(bvh.stack_need() >= 2 && bvh.stack_need() <= 3 * levels + 2);
        // Every triangle is in exactly one leaf.
        let mut seen = vec![0u32; tris.len()];
        for &i in &bvh.order {
            seen[i as usize] += 1;
        }
        assert!(seen.iter().all(|&n| n == 1));
    }
}
