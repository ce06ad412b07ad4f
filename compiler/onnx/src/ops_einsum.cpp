// Einsum (torch.einsum, ONNX opset >= 12) as Transpose / Reshape / MatMul: a two-operand
// contraction becomes one batched MatMul of A [batch, free_A, contracted] and B [batch, contracted,
// free_B], with a transpose or reshape only where an operand is not already in that order; a
// one-operand einsum that only permutes becomes a Transpose. Everything else (ellipsis, repeated
// indices, sums over one operand's index, three or more operands) is refused, naming the equation
// and what is unsupported.
#include <algorithm>
#include <numeric>

#include <onnx/onnx_pb.h>

#include "ops.h"

namespace vilrt::onnx::detail {

using ir::OpType;

namespace {

struct Equation {
  std::vector<std::string> in;
  std::string out;
};

Equation parse(const std::string& raw) {
  std::string eq;
  for (char c : raw)
    if (c != ' ') eq += c;
  if (eq.find("...") != std::string::npos) unsupported("equation '{}': ellipsis ('...') is not supported", raw);
  Equation e;
  const size_t arrow = eq.find("->");
  const std::string lhs = eq.substr(0, arrow);
  size_t p = 0;
  while (true) {
    const size_t q = lhs.find(',', p);
    e.in.push_back(lhs.substr(p, q == std::string::npos ? std::string::npos : q - p));
    if (q == std::string::npos) break;
    p = q + 1;
  }
  for (const auto& t : e.in)
    for (char c : t)
      if (!std::isalpha(static_cast<unsigned char>(c))) invalid("equation '{}': '{}' is not an index letter", raw, c);
  if (arrow != std::string::npos) {
    e.out = eq.substr(arrow + 2);
  } else {  // implicit output: the letters used once, in alphabetical order
    std::string all;
    for (const auto& t : e.in) all += t;
    for (char c : all)
      if (std::count(all.begin(), all.end(), c) == 1) e.out += c;
    std::sort(e.out.begin(), e.out.end());
  }
  for (char c : e.out)
    if (!std::isalpha(static_cast<unsigned char>(c)) || std::count(e.out.begin(), e.out.end(), c) != 1)
      invalid("equation '{}': output index '{}' is not a letter used once", raw, c);
  for (size_t k = 0; k < e.in.size(); ++k)
    for (char c : e.in[k])
      if (std::count(e.in[k].begin(), e.in[k].end(), c) != 1)
        unsupported("equation '{}': index '{}' repeats within input {} (a diagonal); not supported", raw, c, k);
  for (char c : e.out) {
    bool found = false;
    for (const auto& t : e.in) found |= t.find(c) != std::string::npos;
    if (!found) invalid("equation '{}': output index '{}' is in no input", raw, c);
  }
  return e;
}

bool has(const std::string& s, char c) { return s.find(c) != std::string::npos; }

// Transposes x (letters `from`) into the letter order `to` (a permutation); no node when equal.
std::string permute(NodeCtx& n, const std::string& x, const std::string& from, const std::string& to,
                    const std::string& suffix) {
  if (from == to) return x;
  std::vector<int64_t> perm;
  for (char c : to) perm.push_back(int64_t(from.find(c)));
  return n.emit(OpType::Transpose, {x}, {{"perm", perm}}, -1, suffix);
}

std::string reshape(NodeCtx& n, const std::string& x, const Shape& to, const std::string& suffix) {
  if (n.ctx.ir_shape(x) == to) return x;
  return n.emit(OpType::Reshape, {x}, {{"shape", std::vector<int64_t>(to.begin(), to.end())}}, -1, suffix);
}

}  // namespace

void import_einsum(NodeCtx& n) {
  const std::string raw = n.attr_string("equation", "");
  if (raw.empty()) invalid("attribute 'equation' is missing or empty");
  const Equation e = parse(raw);
  if (e.in.size() != size_t(n.num_inputs()))
    invalid("equation '{}' has {} inputs, the node {}", raw, e.in.size(), n.num_inputs());
  std::map<char, int64_t> dim;
  for (size_t k = 0; k < e.in.size(); ++k) {
    const Shape& s = n.shape(k);
    if (s.size() != e.in[k].size())
      invalid("equation '{}': input {} has rank {} (shape {}), the equation gives it {} indices", raw, k, s.size(),
              shape_str(s), e.in[k].size());
    for (size_t j = 0; j < s.size(); ++j) {
      const char c = e.in[k][j];
      if (dim.count(c) && dim[c] != s[j])
        unsupported("equation '{}': index '{}' is {} in one input and {} in another (broadcasting is not supported)", raw,
                    c, dim[c], s[j]);
      dim[c] = s[j];
    }
  }
  if (e.in.size() == 1) {
    if (e.in[0].size() != e.out.size())
      unsupported("equation '{}': a one-input einsum that sums over an index is not supported (only permutations)", raw);
    const std::string x = n.data(0);
    if (e.in[0] == e.out) {
      n.alias(0, 0);
      return;
    }
    std::vector<int64_t> perm;
    for (char c : e.out) perm.push_back(int64_t(e.in[0].find(c)));
    n.emit(OpType::Transpose, {x}, {{"perm", perm}});
    return;
  }
  if (e.in.size() != 2)
    unsupported("equation '{}' has {} inputs; only one or two are supported (write the product pairwise)", raw, e.in.size());
  const std::string &la = e.in[0], &lb = e.in[1], &lo = e.out;
  std::string batch, fa, fb, con;
  for (char c : lo)
    if (has(la, c) && has(lb, c)) batch += c;
  for (char c : la) {
    if (has(lb, c) && !has(lo, c)) con += c;
    else if (!has(lb, c) && has(lo, c)) fa += c;
    else if (!has(lb, c)) unsupported("equation '{}': index '{}' is summed over input 0 alone (a reduction); not supported", raw, c);
  }
  for (char c : lb)
    if (!has(la, c) && has(lo, c)) fb += c;
    else if (!has(la, c)) unsupported("equation '{}': index '{}' is summed over input 1 alone (a reduction); not supported", raw, c);
  auto prod = [&](const std::string& s) {
    int64_t p = 1;
    for (char c : s) p *= dim[c];
    return p;
  };
  Shape bshape;
  for (char c : batch) bshape.push_back(dim[c]);
  Shape sa = bshape, sb = bshape, so = bshape;
  sa.push_back(prod(fa));
  sa.push_back(prod(con));
  sb.push_back(prod(con));
  sb.push_back(prod(fb));
  for (char c : fa) so.push_back(dim[c]);
  for (char c : fb) so.push_back(dim[c]);
  const std::string a = reshape(n, permute(n, n.data(0), la, batch + fa + con, "a_perm"), sa, "a_3d");
  const std::string b = reshape(n, permute(n, n.data(1), lb, batch + con + fb, "b_perm"), sb, "b_3d");
  const std::string mm_order = batch + fa + fb;
  Shape mm_shape = bshape;
  mm_shape.push_back(prod(fa));
  mm_shape.push_back(prod(fb));
  const bool need_reshape = mm_shape != so, need_perm = mm_order != lo;
  if (!need_reshape && !need_perm) {
    n.emit(OpType::MatMul, {a, b});
    return;
  }
  std::string y = n.emit(OpType::MatMul, {a, b}, {}, -1, "matmul");
  if (!need_perm) {
    n.emit(OpType::Reshape, {y}, {{"shape", std::vector<int64_t>(so.begin(), so.end())}});
    return;
  }
  y = reshape(n, y, so, "unflatten");
  std::vector<int64_t> perm;
  for (char c : lo) perm.push_back(int64_t(mm_order.find(c)));
  n.emit(OpType::Transpose, {y}, {{"perm", perm}});
}

}  // namespace vilrt::onnx::detail
