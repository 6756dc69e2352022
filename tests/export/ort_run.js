// Runs an ONNX model with ONNX Runtime (npm onnxruntime-node, CPU) on a float32 input file
// and writes every output to OUT_PREFIX.<output name>.bin (float32, row-major). Prints one
// JSON line: {"ok": true, "ort": VERSION, "outputs": {name: dims}}.
//
//   NODE_PATH=build/npm/node_modules node tests/export/ort_run.js MODEL.onnx IN.bin ROWS COLS OUT_PREFIX
'use strict';
const fs = require('fs');

async function main() {
  const [model, input, rows, cols, outPrefix] = process.argv.slice(2);
  if (!outPrefix) {
    console.error('usage: node ort_run.js MODEL.onnx IN.bin ROWS COLS OUT_PREFIX');
    process.exit(2);
  }
  const ort = require('onnxruntime-node');
  const n = Number(rows), d = Number(cols);
  const bytes = fs.readFileSync(input);
  if (bytes.length !== n * d * 4) throw new Error(`${input}: ${bytes.length} bytes, want ${n * d * 4}`);
  const data = new Float32Array(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length));
  // Default graph optimisations (what a deploy stack gets); one thread on a shared box.
  const session = await ort.InferenceSession.create(model, {intraOpNumThreads: 1, interOpNumThreads: 1});
  const feeds = {[session.inputNames[0]]: new ort.Tensor('float32', data, [n, d])};
  const results = await session.run(feeds);
  const outputs = {};
  for (const name of session.outputNames) {
    const t = results[name];
    fs.writeFileSync(`${outPrefix}.${name}.bin`, Buffer.from(t.data.buffer, t.data.byteOffset, t.data.byteLength));
    outputs[name] = t.dims;
  }
  console.log(JSON.stringify({ok: true, ort: ort.env.versions.common, outputs}));
}

main().catch((e) => {
  console.log(JSON.stringify({ok: false, error: String(e && e.message ? e.message : e)}));
  process.exit(1);
});
