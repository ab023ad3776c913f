// Depth-tested triangles in world space, lit one of two ways:
// - the standard look: glTF 2.0 metallic-roughness materials (the specification's
//   appendix B BRDF: GGX distribution, height-correlated Smith visibility, Schlick
//   Fresnel, metals and dielectrics mixed by metalness) under one directional sun with
//   a percentage-closer-filtered shadow map, hemisphere ambient light with an analytic
//   specular term, then Khronos PBR Neutral tone mapping (the sRGB target encodes);
// - the flat look (and flat materials, such as overlays): Lambert from the sun plus an
//   ambient share of the colour, no shadows, no tone mapping.
// Instances place and scale a shared mesh (identity for plain meshes, one per sphere for
// particles and joint dots) and tint it. `vs_skinned` deforms bind-pose vertices by the
// joint palette and morph targets; `vs_line` draws unlit coloured lines; `vs_shadow*`
// draw depth only, from the sun.

struct Frame {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    light_dir: vec4<f32>,   // towards the sun, world space; w: 1 with a shadow map
    ambient: vec4<f32>,     // rgb: the flat look's ambient share; w: a shadow-map texel in metres
    sun: vec4<f32>,         // linear radiance; w: 1 for the flat look
    sky: vec4<f32>,
    ground: vec4<f32>,
    eye: vec4<f32>,         // w: a shadow-map texel in uv units
    inverse_view_proj: mat4x4<f32>,
    horizon: vec4<f32>,     // the sky backdrop's colour at the horizon
    zenith: vec4<f32>,      // and straight up
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

struct Material {
    base_color: vec4<f32>,
    emissive: vec4<f32>,    // w: 1 with a normal map
    pbr: vec4<f32>,         // metallic, roughness, normal scale, occlusion strength
    mode: vec4<f32>,        // alpha mode (0 opaque, 1 mask, 2 blend), cutoff, double-sided, flat
};

@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var base_texture: texture_2d<f32>;
@group(1) @binding(2) var base_sampler: sampler;
@group(1) @binding(3) var mr_texture: texture_2d<f32>;
@group(1) @binding(4) var mr_sampler: sampler;
@group(1) @binding(5) var normal_texture: texture_2d<f32>;
@group(1) @binding(6) var normal_sampler: sampler;
@group(1) @binding(7) var occlusion_texture: texture_2d<f32>;
@group(1) @binding(8) var occlusion_sampler: sampler;
@group(1) @binding(9) var emissive_texture: texture_2d<f32>;
@group(1) @binding(10) var emissive_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) offset: vec3<f32>,
    @location(3) scale: f32,
    @location(4) tint: vec4<f32>,
    @location(5) uv: vec2<f32>,
    @location(6) color: vec4<f32>,
    // A unit tangent with the bitangent's sign in w; w = 0: none (normal maps then
    // take their frame from screen-space derivatives).
    @location(7) tangent: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) world: vec3<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) tangent: vec4<f32>,
};

fn vertex_out(world: vec3<f32>, normal: vec3<f32>, tangent: vec4<f32>, v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.normal = normal;
    out.color = v.tint * v.color;
    out.world = world;
    out.uv = v.uv;
    out.tangent = tangent;
    return out;
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    // Instances only move and scale uniformly: directions stay as they are.
    return vertex_out(v.position * v.scale + v.offset, v.normal, v.tangent, v);
}

const PI: f32 = 3.14159265;

// Khronos PBR Neutral: colours up to about 0.8 pass unchanged (base colours stay
// themselves), brighter ones roll off towards white without shifting hue.
fn pbr_neutral(c_in: vec3<f32>) -> vec3<f32> {
    let start = 0.8 - 0.04;
    let desaturation = 0.15;
    let x = min(c_in.r, min(c_in.g, c_in.b));
    let offset = select(0.04, x - 6.25 * x * x, x < 0.08);
    let c = c_in - offset;
    let peak = max(c.r, max(c.g, c.b));
    if (peak < start) {
        return c;
    }
    let d = 1.0 - start;
    let new_peak = 1.0 - d * d / (peak + d - start);
    let scaled = c * (new_peak / peak);
    let g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return mix(scaled, vec3<f32>(new_peak), g);
}

// The share of the sun reaching `world` (1 in full light): 3x3 bilinear comparisons of
// the shadow map around its texel, offset along the normal against acne.
fn sunlight(world: vec3<f32>, n: vec3<f32>) -> f32 {
    if (frame.light_dir.w < 0.5) {
        return 1.0;
    }
    let texel = frame.eye.w;
    let p = frame.light_view_proj * vec4<f32>(world + n * (frame.ambient.w * 1.5), 1.0);
    let ndc = p.xyz / p.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || ndc.z > 1.0) {
        return 1.0;
    }
    var lit = 0.0;
    for (var y = -1; y <= 1; y++) {
        for (var x = -1; x <= 1; x++) {
            let o = vec2<f32>(f32(x), f32(y)) * texel;
            lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, ndc.z - 0.0015);
        }
    }
    return lit / 9.0;
}

// The normal map's normal in the vertex tangent frame: T made orthogonal to the
// (interpolated) normal, B = w · N × T, as glTF and MikkTSpace define it. `flip` is -1 on
// back faces, whose normal was turned round: the tangent frame turns with it.
fn mapped_normal_tangent(n: vec3<f32>, t: vec4<f32>, flip: f32, uv: vec2<f32>) -> vec3<f32> {
    let m = textureSample(normal_texture, normal_sampler, uv).xyz * 2.0 - 1.0;
    let along = t.xyz - n * dot(n, t.xyz);
    let len2 = dot(along, along);
    if (!(len2 > 0.0)) {
        return n;
    }
    let tu = along * inverseSqrt(len2) * flip;
    let b = cross(n, tu) * t.w * flip;
    let k = material.pbr.z;
    let mapped = tu * (m.x * k) + b * (m.y * k) + n * m.z;
    let l2 = dot(mapped, mapped);
    return select(n, mapped * inverseSqrt(l2), l2 > 0.0);
}

// The normal map's normal, with a tangent frame from the screen-space derivatives of
// position and texture coordinates (for meshes without tangents).
fn mapped_normal(n: vec3<f32>, world: vec3<f32>, uv: vec2<f32>) -> vec3<f32> {
    let dp1 = dpdx(world);
    let dp2 = dpdy(world);
    let duv1 = dpdx(uv);
    let duv2 = dpdy(uv);
    let dp2perp = cross(dp2, n);
    let dp1perp = cross(n, dp1);
    let t = dp2perp * duv1.x + dp1perp * duv2.x;
    let b = dp2perp * duv1.y + dp1perp * duv2.y;
    let scale = max(dot(t, t), dot(b, b));
    let m = textureSample(normal_texture, normal_sampler, uv).xyz * 2.0 - 1.0;
    if (!(scale > 0.0)) {
        return n;
    }
    let inv = inverseSqrt(scale);
    let k = material.pbr.z;
    let mapped = t * inv * (m.x * k) + b * inv * (m.y * k) + n * m.z;
    let len2 = dot(mapped, mapped);
    return select(n, mapped * inverseSqrt(len2), len2 > 0.0);
}

// Light from the sky and the ground for a direction, blended by its height.
fn hemisphere(d: vec3<f32>) -> vec3<f32> {
    return mix(frame.ground.rgb, frame.sky.rgb, clamp(d.y * 0.5 + 0.5, 0.0, 1.0));
}

@fragment
fn fs_main(f: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let mode = material.mode;
    let l = frame.light_dir.xyz;
    if (frame.sun.w > 0.5 || mode.w > 0.5) {
        // Flat: the tint alone (flat draws carry no textures), two-sided Lambert plus
        // ambient, no shadow.
        let albedo = material.base_color * f.color;
        let lambert = abs(dot(normalize(f.normal), l));
        let lit = albedo.rgb * (frame.ambient.rgb + (1.0 - frame.ambient.rgb) * lambert);
        return vec4<f32>(lit, select(1.0, albedo.a, mode.x > 1.5));
    }
    let base = textureSample(base_texture, base_sampler, f.uv);
    var albedo = material.base_color * base * f.color;
    if (mode.x > 0.5 && mode.x < 1.5 && albedo.a < mode.y) {
        discard;
    }
    if (mode.z < 0.5 && !front) {
        discard;
    }
    let alpha = select(1.0, albedo.a, mode.x > 1.5);
    var n = normalize(f.normal);
    if (!front) {
        n = -n;
    }
    if (material.emissive.w > 0.5) {
        if (f.tangent.w != 0.0) {
            n = mapped_normal_tangent(n, f.tangent, select(-1.0, 1.0, front), f.uv);
        } else {
            n = mapped_normal(n, f.world, f.uv);
        }
    }
    let mr = textureSample(mr_texture, mr_sampler, f.uv);
    let metallic = clamp(material.pbr.x * mr.b, 0.0, 1.0);
    let roughness = clamp(material.pbr.y * mr.g, 0.045, 1.0);
    let occlusion = 1.0 + material.pbr.w * (textureSample(occlusion_texture, occlusion_sampler, f.uv).r - 1.0);
    let emissive = material.emissive.rgb * textureSample(emissive_texture, emissive_sampler, f.uv).rgb;

    let v = normalize(frame.eye.xyz - f.world);
    let n_dot_v = max(dot(n, v), 1e-4);
    let c_diff = mix(albedo.rgb, vec3<f32>(0.0), metallic);
    let f0 = mix(vec3<f32>(0.04), albedo.rgb, metallic);
    let a = roughness * roughness;
    let a2 = a * a;

    var color = emissive;
    let n_dot_l = dot(n, l);
    if (n_dot_l > 0.0) {
        let h = normalize(l + v);
        let n_dot_h = max(dot(n, h), 0.0);
        let v_dot_h = max(dot(v, h), 0.0);
        let fresnel = f0 + (1.0 - f0) * pow(1.0 - v_dot_h, 5.0);
        let dd = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
        let distribution = a2 / (PI * dd * dd);
        let vis = 0.5 / (n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
                       + n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2));
        let specular = fresnel * distribution * vis;
        let diffuse = (1.0 - fresnel) * c_diff / PI;
        color += (diffuse + specular) * frame.sun.rgb * n_dot_l * sunlight(f.world, n);
    }
    // Ambient: the hemisphere around the normal for diffuse; towards the reflection, with
    // Karis's analytic fit of the split-sum BRDF, for specular.
    let c0 = vec4<f32>(-1.0, -0.0275, -0.572, 0.022);
    let c1 = vec4<f32>(1.0, 0.0425, 1.04, -0.04);
    let r = roughness * c0 + c1;
    let a004 = min(r.x * r.x, exp2(-9.28 * n_dot_v)) * r.x + r.y;
    let ab = vec2<f32>(-1.04, 1.04) * a004 + r.zw;
    let reflected = reflect(-v, n);
    let glossy = mix(hemisphere(reflected), hemisphere(n), roughness);
    color += (c_diff * hemisphere(n) + (f0 * ab.x + ab.y) * glossy) * occlusion;
    return vec4<f32>(pbr_neutral(color), alpha);
}

// The flat look's own lean stages: no texture coordinates, no world position, no
// material textures; Lambert plus ambient.
struct FlatOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

fn flat_out(world: vec3<f32>, normal: vec3<f32>, v: VertexIn) -> FlatOut {
    var out: FlatOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.normal = normal;
    out.color = v.tint * v.color;
    return out;
}

@vertex
fn vs_flat(v: VertexIn) -> FlatOut {
    return flat_out(v.position * v.scale + v.offset, v.normal, v);
}

@fragment
fn fs_flat(f: FlatOut) -> @location(0) vec4<f32> {
    let lambert = abs(dot(normalize(f.normal), frame.light_dir.xyz));
    let lit = f.color.rgb * (frame.ambient.rgb + (1.0 - frame.ambient.rgb) * lambert);
    return vec4<f32>(lit, 1.0);
}

// Skinning, the same rule as tendon_core's linear blend: morph the bind vertex (the order
// and rule of `skin::blend_morph_targets`; the CPU side uploads non-finite weights as 0), blend the
// palette's 3x4 matrices by the weights, transform the point, and the normal by the
// blend's cofactor matrix (sign of its determinant), normalised. A vertex whose weights
// are all zero keeps its bind position and normal.
struct Skin {
    influences: u32,   // slots per vertex
    targets: u32,      // morph targets
    vertices: u32,
    joints: u32,
    morph_rows: u32,   // delta rows per target: positions, normals (, tangents)
    pad0: u32,
    pad1: u32,
    pad2: u32,
};

@group(2) @binding(0) var<uniform> skin: Skin;
// Three rows per joint (world · P_j · B_j^-1, row-major 3x4), then the morph weights,
// four per vec4.
@group(2) @binding(1) var<storage, read> pose: array<vec4<f32>>;
// Per vertex: `influences` joint indices, then as many weights as f32 bits.
@group(2) @binding(2) var<storage, read> influences: array<u32>;
// Per target: position deltas of every vertex, then normal deltas, then (where
// `morph_rows` is 3) tangent deltas.
@group(2) @binding(3) var<storage, read> morph: array<vec4<f32>>;

struct Skinned {
    world: vec3<f32>,
    normal: vec3<f32>,
    tangent: vec4<f32>,
};

fn skinned(v: VertexIn, vi: u32) -> Skinned {
    var p = v.position;
    var n = v.normal;
    var tan = v.tangent.xyz;
    let weights_at = skin.joints * 3u;
    let rows = skin.morph_rows;
    for (var t = 0u; t < skin.targets; t++) {
        let w = pose[weights_at + t / 4u][t % 4u];
        if (w != 0.0) {
            p += morph[(rows * t) * skin.vertices + vi].xyz * w;
            n += morph[(rows * t + 1u) * skin.vertices + vi].xyz * w;
            if (rows == 3u) {
                tan += morph[(rows * t + 2u) * skin.vertices + vi].xyz * w;
            }
        }
    }
    let k = skin.influences;
    let base = vi * 2u * k;
    var r0 = vec4<f32>(0.0);
    var r1 = vec4<f32>(0.0);
    var r2 = vec4<f32>(0.0);
    var any = false;
    for (var i = 0u; i < k; i++) {
        let w = bitcast<f32>(influences[base + k + i]);
        if (w != 0.0) {
            any = true;
            let j = influences[base + i] * 3u;
            r0 += pose[j] * w;
            r1 += pose[j + 1u] * w;
            r2 += pose[j + 2u] * w;
        }
    }
    var out: Skinned;
    out.world = p;
    out.normal = n;
    out.tangent = vec4<f32>(tan, v.tangent.w);
    if (any) {
        let h = vec4<f32>(p, 1.0);
        out.world = vec3<f32>(dot(r0, h), dot(r1, h), dot(r2, h));
        let x = vec3<f32>(r0.x, r1.x, r2.x);
        let y = vec3<f32>(r0.y, r1.y, r2.y);
        let z = vec3<f32>(r0.z, r1.z, r2.z);
        let cx = cross(y, z);
        let cy = cross(z, x);
        let cz = cross(x, y);
        let sign = select(-1.0, 1.0, dot(x, cx) >= 0.0);
        let r = (cx * n.x + cy * n.y + cz * n.z) * sign;
        let len2 = dot(r, r);
        if (len2 > 0.0) {
            out.normal = r * inverseSqrt(len2);
        }
        // A tangent is a direction along the surface: the matrix itself carries it,
        // and a mirroring blend flips the bitangent.
        let tv = x * tan.x + y * tan.y + z * tan.z;
        let t2 = dot(tv, tv);
        if (v.tangent.w != 0.0 && t2 > 0.0) {
            out.tangent = vec4<f32>(tv * inverseSqrt(t2), v.tangent.w * sign);
        }
    }
    return out;
}

@vertex
fn vs_skinned(v: VertexIn, @builtin(vertex_index) vi: u32) -> VertexOut {
    let s = skinned(v, vi);
    return vertex_out(s.world, s.normal, s.tangent, v);
}

@vertex
fn vs_skinned_flat(v: VertexIn, @builtin(vertex_index) vi: u32) -> FlatOut {
    let s = skinned(v, vi);
    return flat_out(s.world, s.normal, v);
}

// Depth from the sun (the shadow pass reads only the frame's `light_view_proj`).
@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.light_view_proj * vec4<f32>(v.position * v.scale + v.offset, 1.0);
}

@vertex
fn vs_shadow_skinned(v: VertexIn, @builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    return frame.light_view_proj * vec4<f32>(skinned(v, vi).world, 1.0);
}

struct LineIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_line(v: LineIn) -> LineOut {
    var out: LineOut;
    out.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    out.color = v.color;
    return out;
}

@fragment
fn fs_line(f: LineOut) -> @location(0) vec4<f32> {
    return f.color;
}

// The sky backdrop: one triangle over the whole frame, behind everything, coloured by
// how high its view ray points (the horizon's colour at and below the horizon, darker
// further down; the zenith's straight up).
struct SkyOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) ndc: vec2<f32>,
};

@vertex
fn vs_sky(@builtin(vertex_index) i: u32) -> SkyOut {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    var out: SkyOut;
    out.clip = vec4<f32>(xy, 1.0, 1.0);
    out.ndc = xy;
    return out;
}

@fragment
fn fs_sky(f: SkyOut) -> @location(0) vec4<f32> {
    let far = frame.inverse_view_proj * vec4<f32>(f.ndc, 1.0, 1.0);
    let d = normalize(far.xyz / far.w - frame.eye.xyz);
    let up = smoothstep(0.0, 0.65, d.y);
    let down = smoothstep(0.0, -0.4, d.y);
    let c = mix(frame.horizon.rgb, frame.zenith.rgb, up) * (1.0 - 0.45 * down);
    return vec4<f32>(c, 1.0);
}
