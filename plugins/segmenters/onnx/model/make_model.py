#!/usr/bin/env python3
"""Writes the ONNX models the `onnx` segmenter ships and is tested with.

    python3 make_model.py            # model.onnx + labels.txt here, and the test models

Needs the `onnx` package (pip install onnx); nothing at build or run time does.

`model.onnx` is the `learned` segmenter's built-in U-Net (../../learned/model/fcn.json and
fcn.bin, trained by `l2d2 segment-train`) written as a plain ONNX graph, so the ONNX backend
has a real model to run and be measured with. It follows the `onnx` segmenter's convention:

    input   image      float32 [1, 3, H, W]  RGB in 0..1
    output  masks      float32 [N, h, w]     per-pixel probability, h <= H, w <= W
    output  scores     float32 [N]
    output  class_ids  int64   [N]           0-based lines of labels.txt

Here N is one mask per class (a semantic model): the softmax of the class against the
background, at half the image's size (the net shrinks the image 2x first). The engine splits each mask into objects.

The test models (../../../../tests/data/onnx/): one with a fixed input size, and two that
break the convention on purpose, one way each.
"""

import json
import pathlib

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

HERE = pathlib.Path(__file__).resolve().parent
FCN = HERE.parent.parent / "learned" / "model"
TEST_DATA = HERE.parent.parent.parent.parent / "tests" / "data" / "onnx"
OPSET = 17


def load_fcn():
    header = json.loads((FCN / "fcn.json").read_text())
    values = np.fromfile(FCN / "fcn.bin", dtype="<f4")
    tensors, at = {}, 0
    for name, shape in header["tensors"]:
        n = int(np.prod(shape))
        tensors[name] = values[at : at + n].reshape(shape)
        at += n
    assert at == len(values), "fcn.bin holds more values than the header's tensors"
    return header, tensors


def const(name, array):
    return numpy_helper.from_array(np.asarray(array), name)


def fcn_graph(header, t):
    """The U-Net of `plugins/segmenters/learned/src/net.rs`, node for node."""
    s, layers = header["scale"], len(header["filters"])
    unit = 2**layers
    classes = len(header["classes"])
    init = [
        const("mean", np.array(header["mean"], np.float32).reshape(1, 3, 1, 1)),
        const("inv_sd", (1.0 / np.array(header["sd"], np.float32)).reshape(1, 3, 1, 1)),
        const("unit", np.array([unit, unit], np.int64)),
        const("zeros6", np.zeros(6, np.int64)),
        const("hw_start", np.array([2], np.int64)),
        const("hw_end", np.array([4], np.int64)),
        const("axes23", np.array([2, 3], np.int64)),
        const("zero2", np.array([0, 0], np.int64)),
        const("bg_start", np.array([0], np.int64)),
        const("cls_start", np.array([1], np.int64)),
        const("cls_end", np.array([classes], np.int64)),
        const("axis1", np.array([1], np.int64)),
        const("axis0", np.array([0], np.int64)),
        const("class_id_values", np.arange(classes - 1, dtype=np.int64)),
    ]
    for name, value in t.items():
        init.append(const(name, value.astype(np.float32)))
    n = []
    # Shrink by the scale (the mean of each s x s square), then pad to a multiple of 2^layers
    # by repeating the edge, as the plugin does.
    n.append(helper.make_node("AveragePool", ["image"], ["small"], kernel_shape=[s, s], strides=[s, s]))
    n.append(helper.make_node("Shape", ["small"], ["small_shape"]))
    n.append(helper.make_node("Slice", ["small_shape", "hw_start", "hw_end"], ["hw"]))
    n.append(helper.make_node("Mod", ["hw", "unit"], ["hw_rem"]))
    n.append(helper.make_node("Sub", ["unit", "hw_rem"], ["hw_gap"]))
    n.append(helper.make_node("Mod", ["hw_gap", "unit"], ["hw_pad"]))
    n.append(helper.make_node("Concat", ["zeros6", "hw_pad"], ["pads"], axis=0))
    n.append(helper.make_node("Pad", ["small", "pads"], ["padded"], mode="edge"))
    n.append(helper.make_node("Sub", ["padded", "mean"], ["centred"]))
    n.append(helper.make_node("Mul", ["centred", "inv_sd"], ["x"]))
    prev, skips = "x", []
    for i in range(layers):
        n.append(
            helper.make_node(
                "Conv",
                [prev, f"encoder.{i}.weight", f"encoder.{i}.bias"],
                [f"e{i}_pre"],
                kernel_shape=[3, 3],
                strides=[2, 2],
                pads=[1, 1, 1, 1],
            )
        )
        n.append(helper.make_node("Relu", [f"e{i}_pre"], [f"e{i}"]))
        skips.append(f"e{i}")
        prev = f"e{i}"
    skips.pop()
    for j in range(layers):
        n.append(
            helper.make_node(
                "ConvTranspose",
                [prev, f"decoder.{j}.weight", f"decoder.{j}.bias"],
                [f"d{j}_pre"],
                kernel_shape=[2, 2],
                strides=[2, 2],
            )
        )
        n.append(helper.make_node("Relu", [f"d{j}_pre"], [f"d{j}"]))
        prev = f"d{j}"
        if j < layers - 1:
            n.append(helper.make_node("Add", [prev, skips.pop()], [f"d{j}_skip"]))
            prev = f"d{j}_skip"
    n.append(helper.make_node("Conv", [prev, "classifier.weight", "classifier.bias"], ["logits"], kernel_shape=[1, 1]))
    # Each class against the background alone (the softmax of the two), so classes that look
    # alike (a red cube, a red can) do not split an object's probability between them.
    n.append(helper.make_node("Slice", ["logits", "bg_start", "cls_start", "axis1"], ["bg_logit"]))
    n.append(helper.make_node("Slice", ["logits", "cls_start", "cls_end", "axis1"], ["object_logits"]))
    n.append(helper.make_node("Sub", ["object_logits", "bg_logit"], ["margins"]))
    n.append(helper.make_node("Sigmoid", ["margins"], ["objects"]))
    # Drop the padding and the batch axis.
    n.append(helper.make_node("Slice", ["objects", "zero2", "hw", "axes23"], ["cropped"]))
    n.append(helper.make_node("Squeeze", ["cropped", "axis0"], ["masks"]))
    n.append(helper.make_node("ReduceMax", ["masks"], ["scores"], axes=[1, 2], keepdims=0))
    n.append(helper.make_node("Identity", ["class_id_values"], ["class_ids"]))
    return n, init


def io(masks="masks", scores="scores", class_ids="class_ids", size=("height", "width")):
    inputs = [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, *size])]
    outputs = [
        helper.make_tensor_value_info(masks, TensorProto.FLOAT, ["n", "mask_height", "mask_width"]),
        helper.make_tensor_value_info(scores, TensorProto.FLOAT, ["n"]),
        helper.make_tensor_value_info(class_ids, TensorProto.INT64, ["n"]),
    ]
    return inputs, outputs


def save(nodes, init, inputs, outputs, path, doc):
    graph = helper.make_graph(nodes, "segmenter", inputs, outputs, init)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="l2d2")
    model.doc_string = doc
    onnx.checker.check_model(model)
    onnx.save(model, path)
    print(f"wrote {path} ({path.stat().st_size} bytes)")


def renamed(nodes, old, new):
    """A copy of `nodes` with tensor `old` called `new`."""
    out = []
    for node in nodes:
        node = onnx.NodeProto.FromString(node.SerializeToString())
        node.input[:] = [new if x == old else x for x in node.input]
        node.output[:] = [new if x == old else x for x in node.output]
        out.append(node)
    return out


def main():
    header, t = load_fcn()
    nodes, init = fcn_graph(header, t)
    inputs, outputs = io()
    save(nodes, init, inputs, outputs, HERE / "model.onnx", header["description"])
    (HERE / "labels.txt").write_text("".join(c + "\n" for c in header["classes"][1:]))
    print(f"wrote {HERE / 'labels.txt'}")

    TEST_DATA.mkdir(parents=True, exist_ok=True)
    # The masks under another name: the engine must name the outputs it expected.
    inputs, outputs = io(masks="probabilities")
    save(renamed(nodes, "masks", "probabilities"), init, inputs, outputs, TEST_DATA / "wrong-output-names.onnx",
         "the masks output is called probabilities")
    # Masks of rank 2 (each class's map flattened).
    flat = renamed(nodes, "masks", "masks3") + [helper.make_node("Reshape", ["masks3", "flat_shape"], ["masks"])]
    flat_init = init + [const("flat_shape", np.array([len(header["classes"]) - 1, -1], np.int64))]
    inputs, outputs = io()
    outputs[0] = helper.make_tensor_value_info("masks", TensorProto.FLOAT, ["n", "pixels"])
    save(flat, flat_init, inputs, outputs, TEST_DATA / "flat-masks.onnx", "masks of rank 2")
    # A fixed input size (864 x 648, 4:3 like the drawing camera): images are resized to it.
    inputs, outputs = io(size=(648, 864))
    save(nodes, init, inputs, outputs, TEST_DATA / "fixed-size.onnx", "the built-in model at a fixed 864 x 648")


if __name__ == "__main__":
    main()
