// Helpers on the per-frame data (`frame`, declared in the generated interface.glsl from
// brume-render/src/gpu/layout.rs): the pixel rays, as brume-render/src/camera.rs makes them.

// Direction through a point of the image in pixels (a pixel's centre is (i + 0.5, j + 0.5),
// j downwards); its forward component is 1, so view distance times it is the point.
vec3 ray_through(vec2 pixel_point) {
    vec2 ndc = pixel_point / vec2(frame.width, frame.height) * 2.0 - 1.0;
    return frame.forward.xyz + ndc.x * frame.right.xyz - ndc.y * frame.up.xyz;
}

vec3 pixel_ray(uvec2 px) {
    return ray_through(vec2(px) + 0.5);
}
