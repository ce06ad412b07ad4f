// Strided element-wise kernels over a rank-6 index space: unary, binary, gate blend, copy, and the
// per-channel affine (eval BatchNorm).
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

// ------------------------------------------------------------------ strided element-wise

struct RowSplit {
  int64_t rows, len, chunk, chunks;
};
inline RowSplit split_rows(const int64_t* dims, int threads) {
  RowSplit s;
  s.rows = dims[0] * dims[1] * dims[2] * dims[3] * dims[4];
  s.len = dims[5];
  s.chunk = s.len;
  if (s.rows < 4 * threads && s.len > 4096) s.chunk = std::max<int64_t>(1024, (s.len + 4 * threads - 1) / (4 * threads) / VW * VW);
  s.chunks = (s.len + s.chunk - 1) / s.chunk;
  return s;
}
inline int64_t row_offset(const Strided& t, const int64_t* dims, int64_t row) {
  int64_t off = 0;
  for (int d = 4; d >= 0; --d) {
    off += (row % dims[d]) * t.st[d];
    row /= dims[d];
  }
  return off;
}

// Loads a vector of `lanes` elements starting at element index i of a strided row.
inline R row_load(const Strided& t, int64_t base, int64_t i, int lanes) {
  const int64_t s = t.st[5];
  if (s == 1) return lanes >= VW ? ld(t.dt, t.p, base + i) : ld(t.dt, V::first(lanes), t.p, base + i);
  if (s == 0) return V::set1(ld1(t.dt, t.p, base));
  alignas(64) float tmp[VW];
  for (int l = 0; l < VW; ++l) tmp[l] = l < lanes ? ld1(t.dt, t.p, base + (i + l) * s) : 0.f;
  return V::load(tmp);
}
inline void row_store(const Strided& t, int64_t base, int64_t i, int lanes, R v) {
  const int64_t s = t.st[5];
  if (s == 1) {
    if (lanes >= VW) st(t.dt, t.p, base + i, v);
    else st(t.dt, V::first(lanes), t.p, base + i, v);
    return;
  }
  alignas(64) float tmp[VW];
  V::store(tmp, v);
  for (int l = 0; l < lanes; ++l) st1(t.dt, t.p, base + (i + l) * s, tmp[l]);
}

template <typename F>
void for_rows(const int64_t* dims, const Exec& ex, F f) {
  const RowSplit s = split_rows(dims, ex.pool->threads());
  ex.pool->parallel_for(s.rows * s.chunks, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t row = it / s.chunks, c = it % s.chunks;
      const int64_t i0 = c * s.chunk, i1 = std::min(s.len, i0 + s.chunk);
      f(row, i0, i1);
    }
  }, s.rows * s.len);
}

inline R unary_apply(UnaryOp op, const Act& a, R v) {
  if (vilrt::ir::is_activation_code(op)) return act_apply(v, {Activation(op), a.alpha, a.beta});
  if (op == UnaryOp::Erf) return verf(v);
  if (op == UnaryOp::Sqrt) return V::sqrt(v);
  return v;
}

void unary(UnaryOp op, const Act& a, const Strided& x, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t bx = row_offset(x, dims, row), by = row_offset(y, dims, row);
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      row_store(y, by, i, lanes, unary_apply(op, a, row_load(x, bx, i, lanes)));
    }
  });
}

void binary(BinaryOp op, const Strided& a, const Strided& b, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t ba = row_offset(a, dims, row), bb = row_offset(b, dims, row), by = row_offset(y, dims, row);
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      const R va = row_load(a, ba, i, lanes), vb = row_load(b, bb, i, lanes);
      R r;
      switch (op) {
        case BinaryOp::Add: r = V::add(va, vb); break;
        case BinaryOp::Sub: r = V::sub(va, vb); break;
        case BinaryOp::Mul: r = V::mul(va, vb); break;
        case BinaryOp::Div: r = V::div(va, vb); break;
        default: {
          alignas(64) float ta[VW], tb[VW];
          V::store(ta, va);
          V::store(tb, vb);
          for (int l = 0; l < VW; ++l) ta[l] = float(std::pow(double(ta[l]), double(tb[l])));
          r = V::load(ta);
        }
      }
      row_store(y, by, i, lanes, r);
    }
  });
}

void gate_blend(const Strided& g, const Strided& a, const Strided& b, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t bg = row_offset(g, dims, row), ba = row_offset(a, dims, row), bb = row_offset(b, dims, row),
                  by = row_offset(y, dims, row);
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      const R vg = row_load(g, bg, i, lanes), va = row_load(a, ba, i, lanes), vb = row_load(b, bb, i, lanes);
      row_store(y, by, i, lanes, V::fma(vg, V::sub(va, vb), vb));
    }
  });
}

void copy(const Strided& x, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t bx = row_offset(x, dims, row), by = row_offset(y, dims, row);
    if (x.st[5] == 1 && y.st[5] == 1 && x.dt == y.dt) {
      const size_t es = x.dt == DType::F32 ? 4 : 2;
      std::memcpy(static_cast<uint8_t*>(y.p) + (by + i0) * int64_t(es), static_cast<const uint8_t*>(x.p) + (bx + i0) * int64_t(es),
                  size_t(i1 - i0) * es);
      return;
    }
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      row_store(y, by, i, lanes, row_load(x, bx, i, lanes));
    }
  });
}

void channel_affine(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const float* s, const float* t, const Exec& ex) {
  ex.pool->parallel_for(n * c, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t ni = it / c, ci = it % c;
      const int64_t ox = ni * x.sn + ci * x.sc, oy = ni * y.sn + ci * y.sc;
      const R vs = V::set1(s[ci]), vt = V::set1(t[ci]);
      for (int64_t i = 0; i < hw; i += VW) {
        const int lanes = int(std::min<int64_t>(VW, hw - i));
        const M m = V::first(lanes);
        st(y.dt, m, y.p, oy + i, V::fma(ld(x.dt, m, x.p, ox + i), vs, vt));
      }
    }
  }, n * c * hw);
}

}  // namespace
