//! The packet traversal (`Accel::closest_f32_packet`) against the brute-force f64 closest
//! hit and the per-ray f32 path (`Accel::closest_f32`): random triangle soup with incoherent
//! rays, camera-like coherent packets on a renderer-like scene, the AVX2 path against the
//! baseline path, and edge cases (empty scene, one triangle, axis-parallel rays, misses).
//! A test binary of its own: the AVX2 switch is process-wide.

use glam::{Vec3, Vec3A};
use lcdepth_render::bvh::{Accel, Hit32};
use lcdepth_render::packet::{PACKET_SIZE, PacketHits};
use lcdepth_render::sampler::hash;
use lcdepth_render::scene::Triangle;
use lcdepth_render::simd;

fn unit(i: u64, k: u64) -> f64 {
    hash(&[i, k, 777]) as f64 / 4_294_967_296.0
}

type Packet = ([[f32; PACKET_SIZE]; 3], [[f32; PACKET_SIZE]; 3]);

fn packet(rays: &[(Vec3A, Vec3A)]) -> Packet {
    let mut o = [[0.0f32; PACKET_SIZE]; 3];
    let mut d = [[0.0f32; PACKET_SIZE]; 3];
    for (k, (ro, rd)) in rays.iter().enumerate() {
        for a in 0..3 {
            o[a][k] = ro[a];
            d[a][k] = rd[a];
        }
    }
    (o, d)
}

/// `n` triangles of size ~`size` in the unit cube (overlapping).
fn soup(n: u64, size: f32) -> Vec<Triangle> {
    (0..n)
        .map(|i| {
            let c = Vec3::new(unit(i, 0) as f32, unit(i, 1) as f32, unit(i, 2) as f32);
            let v = |k: u64| {
                c + size
                    * Vec3::new(
                        unit(i, k) as f32 - 0.5,
                        unit(i, k + 1) as f32 - 0.5,
                        unit(i, k + 2) as f32 - 0.5,
                    )
            };
            Triangle {
                p: [v(3), v(6), v(9)],
            }
        })
        .collect()
}

/// Two triangles of the axis-aligned rectangle `x0..x1 × y0..y1` at depth `z`.
fn quad(x: [f32; 2], y: [f32; 2], z: f32) -> [Triangle; 2] {
    let p = |i: usize, j: usize| Vec3::new(x[i], y[j], z);
    [
        Triangle {
            p: [p(0, 0), p(1, 0), p(1, 1)],
        },
        Triangle {
            p: [p(0, 0), p(1, 1), p(0, 1)],
        },
    ]
}

/// A renderer-like scene (camera at the origin looking along +z): three cards at 10–35 cm
/// and a tilted, gently curved 120×120 grid behind them (28800 triangles).
fn camera_scene() -> Vec<Triangle> {
    let mut tris = Vec::new();
    tris.extend(quad([-0.012, 0.004], [-0.006, 0.010], 0.10));
    tris.extend(quad([-0.02, 0.03], [-0.025, 0.0], 0.164));
    tris.extend(quad([0.0, 0.06], [-0.01, 0.05], 0.35));
    let n = 120;
    let surf = |i: usize, j: usize| {
        let (u, v) = (i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5);
        let (x, y) = (0.5 * u, 0.4 * v);
        Vec3::new(
            x,
            y,
            0.45 + 0.3 * y + 0.02 * (9.0 * x).sin() * (7.0 * y).cos(),
        )
    };
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (
                surf(i, j),
                surf(i + 1, j),
                surf(i + 1, j + 1),
                surf(i, j + 1),
            );
            tris.push(Triangle { p: [a, b, c] });
            tris.push(Triangle { p: [a, c, d] });
        }
    }
    tris
}

/// Camera-like packets: for each pixel of a `w`×`h` grid of slopes over ±0.5, a packet of rays from points
/// of a 2 mm stop at z = 0 through the pixel's point on the 16.4 cm focus plane.
fn camera_packets(w: u32, h: u32) -> Vec<Packet> {
    let mut out = Vec::new();
    for row in 0..h {
        for col in 0..w {
            let sx = (col as f32 + 0.5) / w as f32 - 0.5;
            let sy = (row as f32 + 0.5) / h as f32 - 0.5;
            let focus = Vec3A::new(sx * 0.164, sy * 0.164, 0.164);
            let rays: Vec<(Vec3A, Vec3A)> = (0..PACKET_SIZE as u64)
                .map(|k| {
                    let i = (row * w + col) as u64 * PACKET_SIZE as u64 + k;
                    let r = 0.001 * unit(i, 40).sqrt() as f32;
                    let phi = std::f32::consts::TAU * unit(i, 41) as f32;
                    let o = Vec3A::new(r * phi.cos(), r * phi.sin(), 0.0);
                    (o, (focus - o).normalize())
                })
                .collect();
            out.push(packet(&rays));
        }
    }
    out
}

/// Incoherent packets: random origins around the unit cube, random directions.
fn random_packets(count: u64) -> Vec<Packet> {
    (0..count)
        .map(|p| {
            let rays: Vec<(Vec3A, Vec3A)> = (0..PACKET_SIZE as u64)
                .map(|k| {
                    let r = p * PACKET_SIZE as u64 + k;
                    let o = Vec3A::new(
                        unit(r, 20) as f32 * 2.0 - 0.5,
                        unit(r, 21) as f32 * 2.0 - 0.5,
                        unit(r, 22) as f32 * 2.0 - 0.5,
                    );
                    let d = Vec3A::new(
                        unit(r, 23) as f32 - 0.5,
                        unit(r, 24) as f32 - 0.5,
                        unit(r, 25) as f32 - 0.5,
                    )
                    .normalize();
                    (o, d)
                })
                .collect();
            packet(&rays)
        })
        .collect()
}

fn lane_ray(p: &Packet, k: usize) -> (Vec3A, Vec3A) {
    let (o, d) = p;
    (
        Vec3A::new(o[0][k], o[1][k], o[2][k]),
        Vec3A::new(d[0][k], d[1][k], d[2][k]),
    )
}

fn same_bits(a: &Hit32, b: &Hit32) -> bool {
    a.triangle == b.triangle
        && a.t.to_bits() == b.t.to_bits()
        && a.b1.to_bits() == b.b1.to_bits()
        && a.b2.to_bits() == b.b2.to_bits()
}

#[derive(Debug, Default)]
struct Tally {
    lanes: usize,
    hits: usize,
    misses: usize,
    /// Lanes where hit/miss or t (beyond f32 tolerance) differ from the brute-force f64 hit.
    brute_t: usize,
    /// Lanes with the brute-force t but another triangle (a tie at a shared edge).
    brute_tri: usize,
    /// Lanes where hit/miss or t (beyond f32 tolerance) differ from `closest_f32`.
    f32_t: usize,
    /// Lanes with `closest_f32`'s t but another triangle.
    f32_tri: usize,
}

/// Compares every lane of every packet with `closest_f32` and the brute-force f64 closest
/// hit; panics on a lane with the same triangle as `closest_f32` but different bits.
fn check(accel: &Accel, packets: &[Packet]) -> Tally {
    let mut tally = Tally::default();
    for (n, p) in packets.iter().enumerate() {
        let hits = accel.closest_f32_packet(&p.0, &p.1);
        for k in 0..PACKET_SIZE {
            tally.lanes += 1;
            let (o, d) = lane_ray(p, k);
            let a = hits.lane(k);
            let c = accel.closest_f32(o, d);
            let b = accel.closest_brute_force(o.as_dvec3(), d.as_dvec3(), 0.0, f64::INFINITY);
            if a.is_some() {
                tally.hits += 1;
            } else {
                tally.misses += 1;
                assert_eq!(hits.t[k], f32::INFINITY);
            }
            match (a, c) {
                (Some(a), Some(c)) if a.triangle == c.triangle => {
                    assert!(
                        same_bits(&a, &c),
                        "packet {n} lane {k}: {a:?} vs closest_f32 {c:?}"
                    );
                }
                (None, None) => {}
                (Some(a), Some(c)) if (a.t - c.t).abs() <= 1e-5 * c.t.max(1.0) => {
                    tally.f32_tri += 1
                }
                _ => {
                    println!("packet {n} lane {k}: {a:?} vs closest_f32 {c:?}");
                    tally.f32_t += 1
                }
            }
            match (a, b) {
                (Some(a), Some(b)) if (a.t as f64 - b.t).abs() <= 1e-5 * b.t.max(1.0) => {
                    if a.triangle as usize != b.triangle {
                        tally.brute_tri += 1;
                    } else {
                        assert!(
                            (a.b1 as f64 - b.b1).abs() < 1e-3 && (a.b2 as f64 - b.b2).abs() < 1e-3,
                            "packet {n} lane {k}: {a:?} vs brute force {b:?}"
                        );
                    }
                }
                (None, None) => {}
                _ => {
                    println!("packet {n} lane {k}: {a:?} vs brute force {b:?}");
                    tally.brute_t += 1
                }
            }
        }
    }
    tally
}

#[test]
fn random_soup_with_incoherent_rays_matches_brute_force_and_closest_f32() {
    let accel = Accel::build(&soup(3000, 0.1));
    let t = check(&accel, &random_packets(2500));
    println!("{t:?}");
    assert!(
        t.hits > 2000 && t.misses > 2000,
        "{t:?}: not a useful test set"
    );
    // The f32 paths may disagree with f64 on rays that graze an edge or a near-tie between
    // overlapping triangles (the CWBVH test allows 20 in 20000).
    assert!(t.brute_t + t.brute_tri <= 20, "{t:?}");
    assert!(t.f32_t + t.f32_tri <= 4, "{t:?}");
}

#[test]
fn coherent_camera_packets_match_brute_force_and_closest_f32() {
    let accel = Accel::build(&camera_scene());
    let t = check(&accel, &camera_packets(48, 36));
    println!("{t:?}");
    assert!(t.hits > t.lanes / 2 && t.misses > 100, "{t:?}");
    assert!(t.brute_t <= t.lanes / 1000 + 5, "{t:?}");
    assert!(t.f32_t <= t.lanes / 1000 + 5, "{t:?}");
    // Rays through a shared edge of two triangles may choose either.
    assert!(t.brute_tri + t.f32_tri <= t.lanes / 100, "{t:?}");
}

fn bits(h: &PacketHits) -> Vec<u32> {
    h.triangle
        .iter()
        .copied()
        .chain(h.t.iter().map(|x| x.to_bits()))
        .chain(h.b1.iter().map(|x| x.to_bits()))
        .chain(h.b2.iter().map(|x| x.to_bits()))
        .collect()
}

#[test]
fn avx2_and_baseline_paths_give_the_same_bits() {
    let soup = Accel::build(&soup(3000, 0.1));
    let cam = Accel::build(&camera_scene());
    let soup_packets = random_packets(500);
    let cam_packets = camera_packets(32, 24);
    let run = || {
        simd::run(|| {
            let mut out = Vec::new();
            for p in &soup_packets {
                out.extend(bits(&soup.closest_f32_packet(&p.0, &p.1)));
            }
            for p in &cam_packets {
                out.extend(bits(&cam.closest_f32_packet(&p.0, &p.1)));
            }
            out
        })
    };
    simd::set_enabled(true);
    println!("AVX2 path available: {}", simd::active());
    let wide = run();
    simd::set_enabled(false);
    assert!(!simd::active());
    let base = run();
    simd::set_enabled(true);
    assert_eq!(wide.len(), base.len());
    let hits = wide[..]
        .chunks(4 * PACKET_SIZE)
        .map(|c| c[..PACKET_SIZE].iter().filter(|&&t| t != u32::MAX).count())
        .sum::<usize>();
    assert!(hits > 1000, "{hits} hits: not a useful test set");
    assert!(wide == base, "AVX2 and baseline hits differ");
}

#[test]
fn empty_scene_misses_everything() {
    let accel = Accel::build(&[]);
    let p = &random_packets(1)[0];
    assert_eq!(accel.closest_f32_packet(&p.0, &p.1), PacketHits::MISS);
}

#[test]
fn single_triangle_scene() {
    // The binary tree is a single leaf: a 4-wide root with one child.
    let tri = Triangle {
        p: [
            Vec3::new(-1.0, -1.0, 2.0),
            Vec3::new(1.0, -1.0, 2.0),
            Vec3::new(0.0, 1.0, 2.0),
        ],
    };
    let accel = Accel::build(&[tri]);
    let rays: Vec<(Vec3A, Vec3A)> = (0..PACKET_SIZE)
        .map(|k| {
            let x = k as f32 * 0.3 - 1.05;
            (Vec3A::new(x, 0.0, 0.0), Vec3A::Z)
        })
        .collect();
    let p = packet(&rays);
    let h = accel.closest_f32_packet(&p.0, &p.1);
    for (k, &(o, d)) in rays.iter().enumerate() {
        let b = accel.closest_brute_force(o.as_dvec3(), d.as_dvec3(), 0.0, f64::INFINITY);
        // Inside the triangle at y = 0 exactly where |x| < 0.5.
        assert_eq!(b.is_some(), o.x.abs() < 0.5, "lane {k}");
        match (h.lane(k), accel.closest_f32(o, d)) {
            (Some(a), Some(c)) => {
                assert!(same_bits(&a, &c), "lane {k}");
                assert_eq!(a.t, 2.0);
            }
            (None, None) => assert!(b.is_none(), "lane {k}"),
            (a, c) => panic!("lane {k}: {a:?} vs {c:?}"),
        }
    }
}

/// Six faces (12 triangles) of the box `lo..hi`.
fn cube(lo: Vec3, hi: Vec3) -> Vec<Triangle> {
    let mut out = Vec::new();
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for side in [lo[a], hi[a]] {
            let p = |u: f32, v: f32| {
                let mut q = Vec3::ZERO;
                q[a] = side;
                q[b] = u;
                q[c] = v;
                q
            };
            let (p00, p10, p11, p01) = (
                p(lo[b], lo[c]),
                p(hi[b], lo[c]),
                p(hi[b], hi[c]),
                p(lo[b], hi[c]),
            );
            out.push(Triangle { p: [p00, p10, p11] });
            out.push(Triangle { p: [p00, p11, p01] });
        }
    }
    out
}

#[test]
fn axis_parallel_rays_and_origins_on_box_planes() {
    // Boxes whose faces lie on the planes x, y, z ∈ {0, 0.25, 0.5, …}; rays along ±axes
    // (with +0 and −0 in the other components) starting on those planes and between them.
    let mut tris = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            let lo = Vec3::new(i as f32 * 0.5, j as f32 * 0.5, (i + j) as f32 * 0.25);
            tris.extend(cube(lo, lo + Vec3::splat(0.25)));
        }
    }
    let accel = Accel::build(&tris);
    let coords = [-0.25f32, 0.0, 0.1, 0.25, 0.3, 0.5, 0.75, 1.0, 1.25, 1.6];
    let mut rays = Vec::new();
    for (n, &u) in coords.iter().enumerate() {
        for &v in &coords {
            for a in 0..3 {
                for s in [1.0f32, -1.0] {
                    let mut d = [0.0f32; 3];
                    d[a] = s;
                    // Negative zeros in the other components for half the rays.
                    if n % 2 == 1 {
                        d[(a + 1) % 3] = -0.0;
                        d[(a + 2) % 3] = -0.0;
                    }
                    let mut o = [0.0f32; 3];
                    o[a] = if s > 0.0 { -1.0 } else { 3.0 };
                    o[(a + 1) % 3] = u;
                    o[(a + 2) % 3] = v;
                    rays.push((Vec3A::from_array(o), Vec3A::from_array(d)));
                }
            }
        }
    }
    let packets: Vec<Packet> = rays.chunks_exact(PACKET_SIZE).map(packet).collect();
    let t = check(&accel, &packets);
    println!("{t:?}");
    assert!(t.hits > 100 && t.misses > 100, "{t:?}");
    // Every coordinate is exact in f32, so the f32 distances are the f64 ones; only the choice
    // between the faces meeting at an edge is arbitrary.
    assert_eq!(t.brute_t, 0, "{t:?}");
    for p in &packets {
        let h = accel.closest_f32_packet(&p.0, &p.1);
        for k in 0..PACKET_SIZE {
            assert!(h.t[k] > 0.0 && !h.t[k].is_nan());
        }
    }
}

#[test]
fn packet_that_misses_everything() {
    let accel = Accel::build(&soup(500, 0.1));
    // Rays from outside the unit cube pointing away from it.
    let rays: Vec<(Vec3A, Vec3A)> = (0..PACKET_SIZE)
        .map(|k| {
            let d = Vec3A::new(1.0, 0.1 * k as f32, -0.05 * k as f32).normalize();
            (Vec3A::new(1.2, 0.5, 0.5), d)
        })
        .collect();
    let p = packet(&rays);
    assert_eq!(accel.closest_f32_packet(&p.0, &p.1), PacketHits::MISS);
    for (o, d) in rays {
        assert!(accel.closest_f32(o, d).is_none());
        assert!(
            accel
                .closest_brute_force(o.as_dvec3(), d.as_dvec3(), 0.0, f64::INFINITY)
                .is_none()
        );
    }
    // And the same rays reversed hit something.
    let back: Vec<(Vec3A, Vec3A)> = (0..PACKET_SIZE)
        .map(|k| {
            let (o, d) = lane_ray(&p, k);
            (o, -d)
        })
        .collect();
    let q = packet(&back);
    let h = accel.closest_f32_packet(&q.0, &q.1);
    assert!(h.triangle.iter().filter(|&&t| t != u32::MAX).count() >= 4);
}

#[test]
fn a_lane_hit_does_not_depend_on_the_other_lanes() {
    // The same rays regrouped into other packets (lane k of packet p moved to packet
    // (p + 3k) mod n, lane 7 − k): every ray's hit must be the same bits.
    let cases = [
        (Accel::build(&soup(3000, 0.1)), random_packets(400)),
        (Accel::build(&camera_scene()), camera_packets(20, 20)),
    ];
    for (accel, packets) in &cases {
        let n = packets.len();
        let mut moved = vec![([[0.0f32; PACKET_SIZE]; 3], [[0.0f32; PACKET_SIZE]; 3]); n];
        for (p, (o, d)) in packets.iter().enumerate() {
            for k in 0..PACKET_SIZE {
                let (q, j) = ((p + 3 * k) % n, PACKET_SIZE - 1 - k);
                for a in 0..3 {
                    moved[q].0[a][j] = o[a][k];
                    moved[q].1[a][j] = d[a][k];
                }
            }
        }
        let mut hits = 0;
        for (p, (o, d)) in packets.iter().enumerate() {
            let h = accel.closest_f32_packet(o, d);
            for k in 0..PACKET_SIZE {
                let (q, j) = ((p + 3 * k) % n, PACKET_SIZE - 1 - k);
                let g = accel.closest_f32_packet(&moved[q].0, &moved[q].1);
                assert_eq!(h.triangle[k], g.triangle[j], "packet {p} lane {k}");
                assert_eq!(h.t[k].to_bits(), g.t[j].to_bits(), "packet {p} lane {k}");
                assert_eq!(h.b1[k].to_bits(), g.b1[j].to_bits(), "packet {p} lane {k}");
                assert_eq!(h.b2[k].to_bits(), g.b2[j].to_bits(), "packet {p} lane {k}");
                hits += usize::from(h.triangle[k] != u32::MAX);
            }
        }
        assert!(hits > 500, "{hits} hits: not a useful test set");
    }
}

#[test]
fn shared_edges_resolve_ties_by_a_rule_of_the_ray_alone() {
    // Rays exactly through the diagonal of axis-aligned quads hit both triangles at the
    // same t: the packet path must report one of them, with that t, for every grouping.
    let mut tris = Vec::new();
    for i in 0..8 {
        let x = i as f32 * 0.25;
        tris.extend(quad([x, x + 0.25], [x, x + 0.25], 1.0 + i as f32 * 0.125));
    }
    let accel = Accel::build(&tris);
    let rays: Vec<(Vec3A, Vec3A)> = (0..64)
        .map(|i| {
            // Points on the diagonals x = y (exact in f32), straight along +z.
            let u = (i as f32 + 0.5) / 32.0;
            (Vec3A::new(u, u, 0.0), Vec3A::Z)
        })
        .collect();
    let packets: Vec<Packet> = rays.chunks_exact(PACKET_SIZE).map(packet).collect();
    let t = check(&accel, &packets);
    println!("{t:?}");
    assert_eq!(t.brute_t + t.f32_t, 0, "{t:?}");
    assert_eq!(t.misses, 0, "{t:?}");
    // The same rays in reverse order (other packets, other lanes): the same triangles.
    let reversed: Vec<(Vec3A, Vec3A)> = rays.iter().rev().copied().collect();
    let back: Vec<Packet> = reversed.chunks_exact(PACKET_SIZE).map(packet).collect();
    let tri = |ps: &[Packet]| -> Vec<u32> {
        ps.iter()
            .flat_map(|p| accel.closest_f32_packet(&p.0, &p.1).triangle)
            .collect()
    };
    let mut b = tri(&back);
    b.reverse();
    assert_eq!(tri(&packets), b);
}

#[test]
fn deep_tree_uses_the_heap_stack_and_still_agrees() {
    // Triangles at exponentially growing distances (×1.5 each) make a deep, unbalanced tree
    // whose stack bound exceeds the fixed on-stack array: the traversal must take the heap
    // stack of exactly that bound and give the same hits.
    let tris: Vec<Triangle> = (0..200)
        .map(|i| {
            let s = 1.5f32.powi(i - 100);
            let c = Vec3::splat(s);
            Triangle {
                p: [c, c + Vec3::X * (0.5 * s), c + Vec3::Y * (0.5 * s)],
            }
        })
        .collect();
    let accel = Accel::build(&tris);
    assert!(
        accel.packet().stack_need() > 64,
        "stack bound {}: not a deep tree",
        accel.packet().stack_need()
    );
    // Straight down onto each triangle from above it, and slanted rays through the origin,
    // for triangles from 1e-6 to 1e6 in size (smaller ones are below f32 Möller–Trumbore's
    // range: det ∝ size³ underflows).
    let mut rays = Vec::new();
    for i in (66..134).step_by(2) {
        let s = 1.5f32.powi(i - 100);
        rays.push((Vec3A::new(1.1 * s, 1.1 * s, 2.0 * s), -Vec3A::Z));
        rays.push((
            Vec3A::new(-s, -s, -s),
            Vec3A::new(1.0 + (i % 7) as f32 * 0.01, 1.0, 1.05).normalize(),
        ));
    }
    let packets: Vec<Packet> = rays.chunks_exact(PACKET_SIZE).map(packet).collect();
    let t = check(&accel, &packets);
    println!("{t:?}");
    assert!(t.hits >= 30, "{t:?}");
    // Against the f64 truth only: for these straight-down rays, whose x and y direction
    // components are exactly zero, `closest_f32` (the CWBVH) moves the traversal origin by a
    // fraction of the scene's size, larger than the smallest triangles of a scene spanning 12
    // decades, and misses those (its `f32_t` count is printed).
    assert_eq!(t.brute_t, 0, "{t:?}");
}
