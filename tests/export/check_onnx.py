#!/usr/bin/env python3
"""Checks an rgmt policy export with the ONNX reference tools (Debian's python3-onnx):
onnx.checker (full check) and strict shape inference. Prints one JSON line:
  {"ok": true, "ir_version": 8, "opset": 17, "input_shape": ["batch", D],
   "output_shapes": {"actions": ["batch", 29], ...}, "inferred_values": N, "nodes": N,
   "metadata_keys": [...]}
Exit 1 with the checker's message on a failed check.

  /usr/bin/python3 tests/export/check_onnx.py MODEL.onnx
"""
import json
import sys

import onnx
from onnx import checker, shape_inference


def dims(value_info):
    return [d.dim_param if d.dim_param else d.dim_value
            for d in value_info.type.tensor_type.shape.dim]


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    model = onnx.load(sys.argv[1])
    try:
        checker.check_model(model, full_check=True)
        inferred = shape_inference.infer_shapes(model, check_type=True, strict_mode=True)
    except Exception as e:  # the checker's own exception types differ across versions
        print(json.dumps({"ok": False, "error": str(e)}))
        return 1
    print(json.dumps({
        "ok": True,
        "ir_version": model.ir_version,
        "opset": [o.version for o in model.opset_import if o.domain in ("", "ai.onnx")][0],
        "input_shape": dims(model.graph.input[0]),
        "output_shapes": {o.name: dims(o) for o in inferred.graph.output},
        "inferred_values": len(inferred.graph.value_info),
        "nodes": len(model.graph.node),
        "metadata_keys": [p.key for p in model.metadata_props],
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
