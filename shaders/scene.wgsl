// The 3D scene: lit, two-sided triangles (wing, wake sheet, vortex cores) and unlit lines
// (edges, grid, axes, wake filaments); the alpha is the opacity of the translucent ones
// (the opaque pipelines ignore it).
// Colours arrive already in sRGB and are written as they are into a non-sRGB target,
// which the window shows through egui and the headless path writes to PNG unchanged.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: direction towards the light (world); w unused.
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) colour: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    // Lines carry a zero normal and are drawn unlit.
    if (dot(v.normal, v.normal) < 0.25) {
        return v.colour;
    }
    // Two-sided diffuse: a thin surface is lit from whichever side faces the light.
    let n = normalize(v.normal);
    let diffuse = abs(dot(n, normalize(u.light.xyz)));
    return vec4<f32>(v.colour.rgb * (0.55 + 0.45 * diffuse), v.colour.a);
}
