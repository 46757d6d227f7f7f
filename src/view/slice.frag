#version 300 es
// sdfbake view: one axis-aligned slice of the grid, fitted into the canvas (view::slice_index),
// coloured by the diverging map, with contour lines and the zero set drawn bold.
precision highp float;
precision highp int;
precision highp sampler3D;

uniform sampler3D uVol;
uniform sampler2D uLut;   // LUT_SIZE x 1, sRGB bytes
uniform vec3 uDims;
uniform float uH;
uniform vec2 uRes;
uniform int uAxis;
uniform float uPos;       // fraction of the sample box along the axis
uniform float uRange;     // values -range..range span the map
uniform float uCStep;     // contour spacing (mesh units)
uniform int uContours;

out vec4 outColor;

void main() {
  int ua = uAxis == 0 ? 1 : 0;
  int va = uAxis == 2 ? 1 : 2;
  vec3 ext = uDims - 1.0;
  float du = max(ext[ua], 1e-6);
  float dv = max(ext[va], 1e-6);
  float scale = min(uRes.x / du, uRes.y / dv);
  float u = (gl_FragCoord.x - 0.5 * uRes.x) / scale + 0.5 * du;
  float v = (gl_FragCoord.y - 0.5 * uRes.y) / scale + 0.5 * dv;
  if (u < 0.0 || u > ext[ua] || v < 0.0 || v > ext[va]) {
    outColor = vec4(0.13, 0.13, 0.14, 1.0);
    return;
  }
  vec3 x = vec3(0.0);
  x[ua] = u;
  x[va] = v;
  x[uAxis] = clamp(uPos, 0.0, 1.0) * ext[uAxis];
  float val = texture(uVol, (x + 0.5) / uDims).r * uH;
  float t = clamp(0.5 + 0.5 * val / uRange, 0.0, 1.0);
  int li = int(floor(t * 255.0 + 0.5));
  vec3 c = texelFetch(uLut, ivec2(li, 0), 0).rgb;
  if (uContours != 0) {
    // Lines one pixel wide whatever the zoom: distance to the nearest level in pixels.
    float s = val / uCStep;
    float fw = max(fwidth(s), 1e-6);
    float dl = abs(fract(s + 0.5) - 0.5) / fw;
    c = mix(c * 0.45, c, smoothstep(0.5, 1.2, dl));
    float dz = abs(val) / max(fwidth(val), 1e-12);
    c = mix(vec3(0.0), c, smoothstep(1.0, 2.2, dz));
  }
  outColor = vec4(c, 1.0);
}
