// texel4.glsl — NC4HW4 views read as RGBA texels (one texel = the 4 channels of a pixel) and written
// as 4-vectors: what the texel families share (conv4 / dw4 through epilogue4.glsl, pool4, scale4).
// A texel view k carries strides in texels (pi[2k]) and the texel offset of element 0 in its buffer
// (pi[2k+1].x); a storage view written as vec4 has element strides that are multiples of 4.
#define TST(k) PI(2 * (k))
#define TOFF(k) PI(2 * (k) + 1).x
int tat(int k, int n, int c4, int h, int w) {
  const ivec4 s = TST(k);
  return TOFF(k) + n * s.x + c4 * s.y + h * s.z + w * s.w;
}
// Index of the 4-vector (n, quad c4, h, w) in storage view k (NC4HW4, offset and strides multiples of 4).
int vat4(int k, int n, int c4, int h, int w) {
  const ivec4 s = VST(k);
  return (VOFF(k) + n * s.x + c4 * s.y + h * s.z + w * s.w) >> 2;
}
// Y (storage binding 1) written one 4-vector per texel, in the storage type. (Packing FP16 pairs
// into uints with packHalf2x16 was measured on lavapipe: no faster than f16vec4 writes.)
layout(std430, binding = 1) writeonly buffer Y4_ { sfpvec4 Y4[]; };
#define STORE4(i, v) Y4[i] = sfpvec4(v)

// Lanes of quad c4 that are real channels (c < C).
bvec4 quad_lanes(int c4, int C) { return lessThan(ivec4(4 * c4) + ivec4(0, 1, 2, 3), ivec4(C)); }
