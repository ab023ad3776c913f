// Lit, depth-tested triangles in world space: Lambert from one directional light plus
// ambient. Instances place and scale a shared mesh (identity for plain meshes, one per
// particle for the instanced spheres).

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
