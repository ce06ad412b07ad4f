// ONNX Runtime (onnxruntime-node) baseline: times the same ONNX model on the same raw inputs with
// the same thread count as `vilrt bench`, writes the outputs for the max-abs-diff comparison.
// usage: node ort_bench.mjs MODEL.onnx IO_DIR THREADS WARMUP ITERATIONS REPEATS OUT_DIR
import * as ort from 'onnxruntime-node';
import fs from 'node:fs';
import path from 'node:path';

const [model, ioDir, threads, warmup, iterations, repeats, outDir] = process.argv.slice(2);
if (!outDir) {
  console.error('usage: node ort_bench.mjs MODEL.onnx IO_DIR THREADS WARMUP ITERATIONS REPEATS OUT_DIR');
  process.exit(2);
}
const io = JSON.parse(fs.readFileSync(path.join(ioDir, 'io.json'), 'utf8'));
const session = await ort.InferenceSession.create(model, {
  intraOpNumThreads: Number(threads),
  interOpNumThreads: 1,
  executionMode: 'sequential',
  graphOptimizationLevel: 'all',
  executionProviders: ['cpu'],
});
const feeds = {};
for (const [name, d] of Object.entries(io.inputs)) {
  const buf = fs.readFileSync(path.join(ioDir, d.file));
  const data = new Float32Array(buf.buffer, buf.byteOffset, buf.byteLength / 4);
  feeds[name] = new ort.Tensor('float32', Float32Array.from(data), d.shape);
}
let out;
const samples = [], fps = [];
const cpu0 = process.cpuUsage();
for (let r = 0; r < Number(repeats); ++r) {
  for (let i = 0; i < Number(warmup); ++i) out = await session.run(feeds);
  let sum = 0;
  for (let i = 0; i < Number(iterations); ++i) {
    const t0 = process.hrtime.bigint();
    out = await session.run(feeds);
    const ms = Number(process.hrtime.bigint() - t0) / 1e6;
    samples.push(ms);
    sum += ms;
  }
  fps.push(Number(iterations) * 1000 / sum);
}
const cpu = process.cpuUsage(cpu0);
const runs = Number(repeats) * (Number(iterations) + Number(warmup));
fs.mkdirSync(outDir, { recursive: true });
for (const [name, t] of Object.entries(out)) fs.writeFileSync(path.join(outDir, name + '.f32'), Buffer.from(t.data.buffer, t.data.byteOffset, t.data.byteLength));
const s = [...samples].sort((a, b) => a - b);
const q = (p) => s[Math.min(s.length - 1, Math.ceil(p * s.length) - 1)];
const mean = samples.reduce((a, b) => a + b, 0) / samples.length;
const fm = fps.reduce((a, b) => a + b, 0) / fps.length;
const fsd = fps.length > 1 ? Math.sqrt(fps.reduce((a, b) => a + (b - fm) ** 2, 0) / (fps.length - 1)) : 0;
const med = s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
console.log(JSON.stringify({
  engine: 'onnxruntime-node ' + (ort.env.versions?.node ?? ''), threads: Number(threads),
  fps_mean: fm, fps_sd: fsd, fps_per_repeat: fps,
  latency_ms: { min: s[0], median: med, mean, p90: q(0.9), p99: q(0.99), max: s[s.length - 1] },
  cpu_ms_per_inference: { user: cpu.user / 1000 / runs, sys: cpu.system / 1000 / runs },
}));
