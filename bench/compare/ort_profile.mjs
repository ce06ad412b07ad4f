// Per-node times of ONNX Runtime on the same model/inputs (its built-in profiler), summed per node
// name over the profiled runs, for a node-by-node comparison with `vilrt bench --profile`.
// usage: node ort_profile.mjs MODEL.onnx IO_DIR THREADS RUNS OUT.json
import * as ort from 'onnxruntime-node';
import fs from 'node:fs';
import path from 'node:path';

const [model, ioDir, threads, runs, outFile] = process.argv.slice(2);
const io = JSON.parse(fs.readFileSync(path.join(ioDir, 'io.json'), 'utf8'));
const session = await ort.InferenceSession.create(model, {
  intraOpNumThreads: Number(threads), interOpNumThreads: 1, executionMode: 'sequential',
  graphOptimizationLevel: 'all', enableProfiling: true, profileFilePrefix: path.join(path.dirname(outFile), 'ort_profile'),
});
const feeds = {};
for (const [name, d] of Object.entries(io.inputs)) {
  const buf = fs.readFileSync(path.join(ioDir, d.file));
  feeds[name] = new ort.Tensor('float32', Float32Array.from(new Float32Array(buf.buffer, buf.byteOffset, buf.byteLength / 4)), d.shape);
}
await session.run(feeds);
for (let i = 0; i < Number(runs); ++i) await session.run(feeds);
let file = await session.endProfiling();
if (typeof file !== 'string') {  // older bindings return nothing: take the newest file with our prefix
  const dir = path.dirname(outFile);
  file = fs.readdirSync(dir).filter((f) => f.startsWith('ort_profile') && f.endsWith('.json'))
    .map((f) => path.join(dir, f)).sort((a, b) => fs.statSync(b).mtimeMs - fs.statSync(a).mtimeMs)[0];
}
const ev = JSON.parse(fs.readFileSync(file, 'utf8'));
const per = {};
for (const e of ev) {
  if (e.cat !== 'Node' || !e.name.endsWith('_kernel_time')) continue;
  const n = e.name.replace(/_kernel_time$/, '');
  per[n] ??= { op: e.args?.op_name ?? '', us: 0, count: 0 };
  per[n].us += e.dur;
  per[n].count += 1;
}
const rows = Object.entries(per).map(([name, v]) => ({ name, op: v.op, ms: v.us / 1000 / (Number(runs) + 1) }));
rows.sort((a, b) => b.ms - a.ms);
fs.writeFileSync(outFile, JSON.stringify(rows, null, 1));
console.log(`ORT per-node total ${rows.reduce((a, r) => a + r.ms, 0).toFixed(1)} ms (${rows.length} nodes); profile ${file}`);
