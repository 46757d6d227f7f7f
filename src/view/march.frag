#version 300 es
// sdfbake view: sphere tracing of the grid texture, the CPU grid marcher and shader line for
// line (src/march/sphere.rs, src/march/mod.rs trace_grid, src/render/shade.rs).
precision highp float;
precision highp int;
precision highp sampler3D;

uniform sampler3D uVol;   // samples in voxel units, hardware trilinear
uniform sampler3D uErr;   // |grid - reference| at cell centres, voxel units (error view)
uniform vec3 uErrDims;    // cells: dims - 1
uniform vec3 uDims;
uniform vec3 uOrigin;
uniform float uH;
uniform vec3 uBoxMin;
uniform vec3 uBoxMax;
uniform vec3 uEye;
uniform vec3 uFwd;
uniform vec3 uRight;
uniform vec3 uUp;
uniform float uTanHalf;
uniform vec2 uRes;
uniform float uEps;
uniform float uFar;
uniform int uMaxSteps;
uniform int uMode;        // 0 shaded, 1 normals, 2 steps, 3 error
uniform float uFloor;
uniform float uScale;
uniform float uNormalH;
uniform float uStepsMax;
uniform float uErrMax;

out vec4 outColor;

// 1 / sqrt 3 as the CPU's f32 `1.0 / 3f32.sqrt()`: the step bound of the trilinear interpolant.
const float INV_SQRT3 = 0.57735026;

// The interpolant at index-space x, clamped to the sample box (MarchGrid::sample_index).
// Sample i sits at texel centre (i + 0.5) / dims, where hardware filtering is exact.
float sampleIdx(vec3 x) {
  x = clamp(x, vec3(0.0), uDims - 1.0);
  return texture(uVol, (x + 0.5) / uDims).r * uH;
}

// The grid as a world-space field (DenseGrid::sample): trilinear inside the sample box, the box
// distance plus the boundary floor outside.
float field(vec3 p) {
  if (all(greaterThanEqual(p, uBoxMin)) && all(lessThanEqual(p, uBoxMax))) {
    return sampleIdx((p - uOrigin) / uH);
  }
  return length(p - clamp(p, uBoxMin, uBoxMax)) + uFloor;
}

// Slab test (march::ray_box): false when the ray misses the box.
bool rayBox(vec3 o, vec3 d, out float t0, out float t1) {
  t0 = -3.4e38;
  t1 = 3.4e38;
  for (int a = 0; a < 3; a++) {
    if (d[a] == 0.0) {
      if (o[a] < uBoxMin[a] || o[a] > uBoxMax[a]) return false;
      continue;
    }
    float inv = 1.0 / d[a];
    float n = (uBoxMin[a] - o[a]) * inv;
    float f = (uBoxMax[a] - o[a]) * inv;
    if (n > f) { float s = n; n = f; f = s; }
    t0 = max(t0, n);
    t1 = min(t1, f);
  }
  return t0 <= t1;
}

vec3 normalTetra(vec3 p, float h) {
  vec3 k0 = vec3(1.0, -1.0, -1.0);
  vec3 k1 = vec3(-1.0, -1.0, 1.0);
  vec3 k2 = vec3(-1.0, 1.0, -1.0);
  vec3 k3 = vec3(1.0, 1.0, 1.0);
  vec3 n = k0 * field(p + k0 * h) + k1 * field(p + k1 * h) + k2 * field(p + k2 * h)
         + k3 * field(p + k3 * h);
  float l = length(n);
  return l > 0.0 ? n / l : vec3(0.0);
}

// Quilez's soft shadow with Aaltonen's closest-approach refinement (shade.rs soft_shadow).
float softShadow(vec3 ro, vec3 rd, float k, float t0, float tmax) {
  float res = 1.0;
  float t = t0;
  float prev = 0.0;
  float stp = 0.0;
  int n = min(uMaxSteps, 128);
  for (int i = 0; i < n; i++) {
    if (t > tmax) break;
    float d = field(ro + rd * t) * INV_SQRT3;
    if (d < uEps) return 0.0;
    float y = stp > 0.0 ? (d * d - prev * prev + stp * stp) / (2.0 * stp) : 0.0;
    float dd = d;
    if (y > 0.0 && y < stp && y < d) {
      dd = sqrt(d * d - y * y);
    } else {
      y = 0.0;
    }
    res = min(res, k * dd / max(t - y, 1e-6));
    prev = d;
    stp = clamp(d, 0.005 * uScale, 0.5 * uScale);
    t += stp;
    if (res < 1e-3) break;
  }
  return clamp(res, 0.0, 1.0);
}

float shadow(vec3 p, vec3 n, vec3 l) {
  vec3 start = p + n * max(max(4.0 * uEps, 1e-3 * uScale), 2.0 * uNormalH);
  float t0 = max(0.01 * uScale, 4.0 * uNormalH);
  float b0, b1;
  if (!rayBox(start, l, b0, b1)) return 1.0;
  return softShadow(start, l, 12.0, t0, min(b1, uFar));
}

float occlusion(vec3 p, vec3 n) {
  float occ = 0.0;
  float w = 1.0;
  for (int i = 0; i < 5; i++) {
    float h = uScale * (0.01 + 0.12 * float(i) / 4.0);
    occ += (h - field(p + n * h)) * w;
    w *= 0.95;
  }
  return clamp(1.0 - 3.0 * occ / uScale, 0.0, 1.0);
}

// The step-count ramp of image.rs `heat`.
vec3 heat(float s) {
  s = clamp(s, 0.0, 1.0);
  vec3 c0 = vec3(0.0, 0.0, 0.02);
  vec3 c1 = vec3(0.26, 0.04, 0.41);
  vec3 c2 = vec3(0.64, 0.17, 0.36);
  vec3 c3 = vec3(0.92, 0.36, 0.16);
  vec3 c4 = vec3(0.99, 0.68, 0.08);
  vec3 c5 = vec3(0.99, 0.99, 0.65);
  if (s <= 0.2) return mix(c0, c1, s / 0.2);
  if (s <= 0.45) return mix(c1, c2, (s - 0.2) / 0.25);
  if (s <= 0.65) return mix(c2, c3, (s - 0.45) / 0.2);
  if (s <= 0.85) return mix(c3, c4, (s - 0.65) / 0.2);
  return mix(c4, c5, (s - 0.85) / 0.15);
}

vec3 gamma(vec3 c) {
  return pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2));
}

void main() {
  float W = uRes.x;
  float H = uRes.y;
  // Camera::ray: image-plane coordinates in units of half the image height, y up.
  float u = (2.0 * gl_FragCoord.x - W) / H;
  float v = (2.0 * gl_FragCoord.y - H) / H;
  vec3 d = normalize(uFwd + (uRight * u + uUp * v) * uTanHalf);

  // trace_grid: clip to the sample box within [0, far], then sphere-trace in index space.
  int kind = 0;  // 0 miss, 1 hit, 2 capped
  int steps = 0;
  float t = 0.0;
  float t0, t1;
  if (rayBox(uEye, d, t0, t1)) {
    t0 = max(t0, 0.0);
    t1 = min(t1, uFar);
    if (t0 <= t1) {
      vec3 oi = (uEye - uOrigin) / uH;
      vec3 di = d / uH;
      t = t0;
      kind = 2;
      steps = uMaxSteps;
      for (int i = 0; i < uMaxSteps; i++) {
        float dd = sampleIdx(oi + di * t) * INV_SQRT3;
        if (dd < uEps) { kind = 1; steps = i; break; }
        t += dd;
        if (t > t1) { kind = 0; steps = i + 1; break; }
      }
    }
  }

  vec3 col;
  if (uMode == 2) {
    col = heat(kind == 2 ? 1.0 : float(steps) / max(uStepsMax, 1.0));
  } else if (kind != 1) {
    if (uMode == 1) {
      col = vec3(0.0);
    } else {
      float s = 0.5 * (dot(d, uUp) + 1.0);
      col = gamma(mix(vec3(0.28, 0.30, 0.34), vec3(0.62, 0.70, 0.82), s));
    }
  } else {
    vec3 p = uEye + d * t;
    vec3 n = normalTetra(p, uNormalH);
    vec3 l = normalize(uRight * 0.45 + uUp * 0.8 - uFwd * 0.4);
    float lambert = max(dot(n, l), 0.0);
    if (uMode == 1) {
      col = clamp(n * 0.5 + 0.5, 0.0, 1.0);
    } else if (uMode == 3) {
      // Cell c's value sits at index position c + 0.5, the texel centre (c + 0.5) / cells.
      float e = texture(uErr, ((p - uOrigin) / uH) / uErrDims).r * uH;
      col = heat(e / max(uErrMax, 1e-30)) * (0.35 + 0.65 * lambert);
    } else {
      float lit = lambert > 0.0 ? lambert * shadow(p, n, l) : 0.0;
      float ao = occlusion(p, n);
      vec3 albedo = vec3(0.78, 0.74, 0.68);
      col = gamma(albedo * (0.18 * ao + (1.0 - 0.18) * lit));
    }
  }
  outColor = vec4(col, 1.0);
}
