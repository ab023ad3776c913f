// Lit, depth-tested triangles in world space: Lambert from one directional light plus
// ambient. Instances place and scale a shared mesh (identity for plain meshes, one per
// sphere for particles and joint dots). `vs_skinned` deforms bind-pose vertices by the
// joint palette and morph targets; `vs_line` draws unlit coloured lines.

struct Frame {
    view_proj: mat4x4<f32>,
    light_dir: vec4<f32>,   // towards the light, world space
    ambient: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) offset: vec3<f32>,
    @location(3) scale: f32,
    @location(4) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = v.position * v.scale + v.offset;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(f.normal);
    // Two-sided: a triangle seen from behind is lit as if it faced the camera.
    let lambert = abs(dot(n, frame.light_dir.xyz));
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
};

@group(1) @binding(0) var<uniform> skin: Skin;
// Three rows per joint (world · P_j · B_j^-1, row-major 3x4), then the morph weights,
// four per vec4.
@group(1) @binding(1) var<storage, read> pose: array<vec4<f32>>;
// Per vertex: `influences` joint indices, then as many weights as f32 bits.
@group(1) @binding(2) var<storage, read> influences: array<u32>;
// Per target: position deltas of every vertex, then normal deltas.
@group(1) @binding(3) var<storage, read> morph: array<vec4<f32>>;

@vertex
fn vs_skinned(v: VertexIn, @builtin(vertex_index) vi: u32) -> VertexOut {
    var p = v.position;
    var n = v.normal;
    let weights_at = skin.joints * 3u;
    for (var t = 0u; t < skin.targets; t++) {
        let w = pose[weights_at + t / 4u][t % 4u];
        if (w != 0.0) {
            p += morph[(2u * t) * skin.vertices + vi].xyz * w;
            n += morph[(2u * t + 1u) * skin.vertices + vi].xyz * w;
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
    var world = p;
    var normal = n;
    if (any) {
        let h = vec4<f32>(p, 1.0);
        world = vec3<f32>(dot(r0, h), dot(r1, h), dot(r2, h));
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
            normal = r * inverseSqrt(len2);
        }
    }
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.normal = normal;
    out.color = v.color;
    return out;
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
