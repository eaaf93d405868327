"""DeepLabV3+ builder, weights files, padded forward, tensor-only checkpoints and device helpers."""

from __future__ import annotations

import json
import os
import pickle
import shlex
from pathlib import Path

import huggingface_hub.constants
import pytest
import safetensors.torch
import timm
import torch

from g2a.device import resolve_device, set_threads
from g2a.errors import ConfigError, G2AError, StaleInputError
from g2a.models import (
    build_model,
    check_compatible,
    checkpoint_provenance,
    forward_padded,
    load_checkpoint,
    load_weights,
    required_multiple,
    save_checkpoint,
)

CLASSES = ["Plant", "Building", "Road", "Sky", "Car", "Ground", "Fence", "Pole", "Others"]


class Payload:
    """Unpickling this runs a shell command that creates `marker`."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {shlex.quote(str(self.marker))}",))


@pytest.fixture(scope="module")
def model() -> torch.nn.Module:
    torch.manual_seed(0)
    return build_model(9).eval()


def provenance(**overrides) -> dict:
    fields = dict(config={"lr": 0.01, "iterations": 10}, inputs={"frames": "ab" * 32}, seed=3,
                  num_classes=9, classes=CLASSES, dataset="synth")
    fields.update(overrides)
    return checkpoint_provenance(**fields)


def assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert torch.equal(a[key].cpu(), b[key].cpu()), key


# --- model building and padded forward ---------------------------------------------------------------


def test_build_gives_nine_class_channels_last_model(model):
    conv = model.encoder.model.conv_stem.weight
    assert conv.is_contiguous(memory_format=torch.channels_last) and not conv.is_contiguous()
    assert required_multiple(model) == 16
    with torch.no_grad():
        logits = forward_padded(model, torch.rand(2, 3, 48, 80))
    assert logits.shape == (2, 9, 48, 80)


def test_forward_padded_crops_back_odd_sizes(model):
    x = torch.rand(1, 3, 50, 70)
    with torch.no_grad():
        logits = forward_padded(model, x)
        assert logits.shape == (1, 9, 50, 70)
        with pytest.raises(RuntimeError, match="divisible"):
            model(x)  # smp itself rejects it
        assert forward_padded(model, torch.rand(1, 3, 5, 7)).shape == (1, 9, 5, 7)  # too small to reflect


def test_forward_padded_keeps_every_pixel_in_place() -> None:
    """Padding goes bottom/right and the crop takes the top-left H x W: a per-pixel network's logits at 50 x 70
    (padded to 64 x 96) are its logits of the unpadded image, pixel by pixel."""
    per_pixel = torch.nn.Conv2d(3, 9, kernel_size=1)
    x = torch.rand(2, 3, 50, 70)
    with torch.no_grad():
        torch.testing.assert_close(forward_padded(per_pixel, x), per_pixel(x))
        tiny = torch.rand(1, 3, 5, 7)  # replicate padding
        torch.testing.assert_close(forward_padded(per_pixel, tiny), per_pixel(tiny))


def test_forward_padded_equals_plain_forward_when_divisible(model):
    x = torch.rand(1, 3, 32, 48)
    with torch.no_grad():
        plain = model(x.contiguous(memory_format=torch.channels_last))
        assert torch.allclose(forward_padded(model, x), plain)


def test_output_stride_8_needs_multiples_of_8():
    model8 = build_model(3, output_stride=8, channels_last=False).eval()
    assert required_multiple(model8) == 8
    with torch.no_grad():
        assert forward_padded(model8, torch.rand(1, 3, 20, 30)).shape == (1, 3, 20, 30)
    with pytest.raises(ConfigError, match="output_stride"):
        build_model(3, output_stride=32)


def test_unknown_encoder_names_key_and_examples():
    with pytest.raises(ConfigError, match="model.encoder") as info:
        build_model(9, encoder="resnet19")
    assert "resnet18" in str(info.value) and "tu-mobilenetv3_small_100" in str(info.value)
    with pytest.raises(ConfigError, match="'tu-nosuchnet'"):
        build_model(9, encoder="tu-nosuchnet")


def test_imagenet_weights_without_network_say_what_to_do(monkeypatch):
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    with pytest.raises(ConfigError, match="encoder_weights: null") as info:
        build_model(9, encoder_weights="imagenet")
    assert "weights_file" in str(info.value)


# --- weights files -----------------------------------------------------------------------------------


def test_weights_file_whole_model_safetensors_and_pth(model, tmp_path):
    state = {k: v.contiguous() for k, v in model.state_dict().items()}
    safetensors.torch.save_file(state, tmp_path / "model.safetensors")
    torch.save({"state_dict": model.state_dict()}, tmp_path / "model.pth")
    for name in ("model.safetensors", "model.pth"):
        loaded = build_model(9, weights_file=tmp_path / name)
        assert_same_state(loaded.state_dict(), model.state_dict())


def test_weights_file_encoder_only_with_and_without_prefix(model, tmp_path):
    encoder_state = model.encoder.state_dict()
    torch.save({f"encoder.{k}": v for k, v in encoder_state.items()}, tmp_path / "prefixed.pt")
    torch.save(dict(encoder_state), tmp_path / "bare.pt")
    for name in ("prefixed.pt", "bare.pt"):
        fresh = build_model(9)
        report = load_weights(fresh, tmp_path / name)
        assert report.kind == "encoder" and report.loaded == len(encoder_state)
        assert_same_state(fresh.encoder.state_dict(), encoder_state)


def test_weights_file_raw_timm_backbone_ignores_classifier(tmp_path):
    backbone = timm.create_model("mobilenetv3_small_100")
    safetensors.torch.save_file(backbone.state_dict(), tmp_path / "timm.safetensors")
    fresh = build_model(9)
    report = load_weights(fresh, tmp_path / "timm.safetensors")
    assert report.kind == "backbone" and "classifier.weight" in report.ignored
    for key, value in fresh.encoder.model.state_dict().items():
        assert torch.equal(value, backbone.state_dict()[key]), key


def test_weights_file_of_a_classification_network_loads_its_backbone_into_smps_encoder(tmp_path):
    """torchvision's resnet .pth (conv1 … layer4 and the fc classifier), as users bring ImageNet weights offline:
    smp's resnet encoder has no fc, so the classifier is ignored and every encoder tensor loaded."""
    fresh = build_model(9, encoder="resnet18")
    network = {key: torch.randn_like(value) if value.is_floating_point() else value
               for key, value in fresh.encoder.state_dict().items()}
    network |= {"fc.weight": torch.zeros(1000, 512), "fc.bias": torch.zeros(1000)}
    torch.save(network, tmp_path / "resnet18-imagenet.pth")
    report = load_weights(fresh, tmp_path / "resnet18-imagenet.pth")
    assert report.kind == "classification network" and set(report.ignored) == {"fc.weight", "fc.bias"}
    assert report.loaded == len(network) - 2
    for key, value in fresh.encoder.state_dict().items():
        assert torch.equal(value, network[key]), key
    network["layer9.weight"] = torch.zeros(1)  # not a classifier: still refused
    torch.save(network, tmp_path / "other.pth")
    with pytest.raises(ConfigError, match="layer9.weight"):
        load_weights(build_model(9, encoder="resnet18"), tmp_path / "other.pth")


def test_head_of_other_class_count_is_skipped_and_reported(model, tmp_path):
    other = build_model(13)
    torch.save(other.state_dict(), tmp_path / "thirteen.pth")
    fresh = build_model(9)
    head_before = fresh.segmentation_head[0].weight.clone()
    report = load_weights(fresh, tmp_path / "thirteen.pth")
    assert set(report.skipped) == {"segmentation_head.0.weight", "segmentation_head.0.bias"}
    assert "segmentation-head" in report.summary() and "random init" in report.summary()
    assert torch.equal(fresh.segmentation_head[0].weight, head_before)
    assert_same_state(fresh.encoder.state_dict(), other.encoder.state_dict())
    assert_same_state(fresh.decoder.state_dict(), other.decoder.state_dict())


def test_weights_file_mismatches_are_config_errors(model, tmp_path):
    state = dict(model.state_dict())
    del state["decoder.block1.0.weight"]
    torch.save(state, tmp_path / "missing.pth")
    with pytest.raises(ConfigError, match="lacks 1 of"):
        build_model(9, weights_file=tmp_path / "missing.pth")
    torch.save({**model.state_dict(), "decoder.extra": torch.zeros(1)}, tmp_path / "extra.pth")
    with pytest.raises(ConfigError, match="does not have"):
        build_model(9, weights_file=tmp_path / "extra.pth")
    torch.save({"fc.weight": torch.zeros(2, 2)}, tmp_path / "foreign.pth")
    with pytest.raises(ConfigError, match="neither the model nor its encoder"):
        build_model(9, weights_file=tmp_path / "foreign.pth")
    with pytest.raises(G2AError, match="not found"):
        build_model(9, weights_file=tmp_path / "absent.pth")


def test_weights_file_without_a_state_dict_names_the_file_and_the_fix(tmp_path):
    torch.save({"epoch": 3, "encoder.x": torch.zeros(1)}, tmp_path / "mixed.pth")
    torch.save([torch.zeros(1)], tmp_path / "list.pth")
    with pytest.raises(G2AError) as error:
        build_model(9, weights_file=tmp_path / "mixed.pth")
    assert str(error.value) == (f"{tmp_path / 'mixed.pth'}: not a weights file: state entry 'epoch' is not a "
                                "named tensor. Fix: give a file that holds a state dict (parameter name -> tensor)")
    with pytest.raises(G2AError, match=r"list\.pth: weights file holds no state dict\. Fix: give a file"):
        build_model(9, weights_file=tmp_path / "list.pth")


def test_weights_file_pickle_payload_is_not_executed(tmp_path):
    marker = tmp_path / "pwned"
    torch.save({"state_dict": {"encoder.x": Payload(marker)}}, tmp_path / "evil.pth")
    with pytest.raises(G2AError, match="refusing to unpickle"):
        build_model(9, weights_file=tmp_path / "evil.pth")
    assert not marker.exists()


# --- checkpoints -------------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["safetensors", "torch"])
def test_checkpoint_round_trip_is_bitwise(model, tmp_path, fmt):
    state = dict(model.state_dict())  # channels_last weights, int64 counters
    state["extra.half"] = torch.randn(3, 5).half()
    state["extra.view"] = torch.arange(12.0).reshape(3, 4).t()  # non-contiguous
    path = save_checkpoint(tmp_path / "ckpt", state, provenance(), fmt=fmt)
    loaded, prov = load_checkpoint(path)
    assert_same_state(loaded, state)
    assert prov == provenance() | {"g2a_version": prov["g2a_version"]}
    assert prov["g2a_kind"] == "checkpoint" and prov["num_classes"] == 9 and prov["classes"] == CLASSES
    assert prov["dataset"] == "synth" and prov["seed"] == 3 and '"lr": 0.01' in prov["config_json"]
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt"]  # atomic: no temporary left behind
    fresh = build_model(9)
    fresh.load_state_dict({k: v for k, v in loaded.items() if not k.startswith("extra.")})
    assert_same_state(fresh.state_dict(), model.state_dict())


def test_checkpoint_as_weights_file(model, tmp_path):
    path = save_checkpoint(tmp_path / "ckpt.safetensors", model.state_dict(), provenance())
    assert_same_state(build_model(9, weights_file=path).state_dict(), model.state_dict())


@pytest.mark.parametrize("writer", ["torch.save", "pickle.dump"])
def test_malicious_pickle_is_refused_and_not_executed(tmp_path, writer):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.ckpt"
    content = {"g2a_format": "g2a-checkpoint/1", "state_dict": {"w": Payload(marker)},
               "provenance_json": "{}"}
    if writer == "torch.save":
        torch.save(content, path)
    else:
        path.write_bytes(pickle.dumps(content, protocol=2))
    with pytest.raises(G2AError, match="refusing to unpickle arbitrary objects"):
        load_checkpoint(path)
    assert not marker.exists()


def test_payload_is_live(tmp_path):
    """The payload above would really run when unpickled: the refusal test is meaningful."""
    marker = tmp_path / "live"
    pickle.loads(pickle.dumps(Payload(marker)))  # deliberately unsafe, on our own bytes
    assert marker.exists()


def test_random_and_truncated_files_are_refused(model, tmp_path):
    (tmp_path / "random.bin").write_bytes(os.urandom(4096))
    (tmp_path / "empty.bin").write_bytes(b"")
    for name in ("random.bin", "empty.bin"):
        with pytest.raises(G2AError, match="not a g2a checkpoint"):
            load_checkpoint(tmp_path / name)
    for fmt in ("safetensors", "torch"):
        path = save_checkpoint(tmp_path / f"full.{fmt}", model.state_dict(), provenance(), fmt=fmt)
        data = path.read_bytes()
        for cut in (len(data) // 2, 100):
            truncated = tmp_path / f"cut{cut}.{fmt}"
            truncated.write_bytes(data[:cut])
            with pytest.raises(G2AError, match="truncated"):
                load_checkpoint(truncated)
    with pytest.raises(G2AError, match="not found"):
        load_checkpoint(tmp_path / "absent")


def test_foreign_tensor_files_and_bad_provenance_are_refused(model, tmp_path):
    safetensors.torch.save_file({"w": torch.zeros(2)}, tmp_path / "plain.safetensors")
    torch.save({"w": torch.zeros(2)}, tmp_path / "plain.pth")
    for name in ("plain.safetensors", "plain.pth"):
        with pytest.raises(G2AError, match="without g2a's metadata"):
            load_checkpoint(tmp_path / name)
    with pytest.raises(G2AError, match="lacks"):
        save_checkpoint(tmp_path / "x", model.state_dict(), {"g2a_kind": "checkpoint"})
    bad = dict(provenance(), g2a_kind="frame_store")
    with pytest.raises(G2AError, match="g2a_kind"):
        save_checkpoint(tmp_path / "x", model.state_dict(), bad)
    with pytest.raises(ValueError, match="1 class names given for num_classes=3"):
        checkpoint_provenance(config={}, inputs={}, seed=0, num_classes=3, classes=["a"], dataset="d")


def test_check_compatible():
    prov = provenance()
    check_compatible(prov, 9, "synth", CLASSES)
    with pytest.raises(StaleInputError, match="13 classes"):
        check_compatible(provenance(num_classes=13, classes=[str(i) for i in range(13)], dataset="airs"),
                         9, "synth")
    with pytest.raises(StaleInputError, match="data set 'synth' instead of 'airsim'"):
        check_compatible(prov, 9, "airsim")
    with pytest.raises(StaleInputError, match="classes"):
        check_compatible(prov, 9, "synth", list(reversed(CLASSES)))
    check_compatible(dict(prov, classes=json.dumps(CLASSES)), 9, "synth", CLASSES)  # JSON-string form


# --- device helpers ----------------------------------------------------------------------------------


def test_resolve_device():
    assert resolve_device("cpu") == torch.device("cpu")
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device().type == expected and resolve_device("auto").type == expected
    with pytest.raises(ConfigError, match="unknown device"):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="CUDA is not available") as info:
            resolve_device("cuda")
        assert "device: cpu" in str(info.value)


def test_cuda_n_becomes_the_current_device(monkeypatch: pytest.MonkeyPatch) -> None:
    """Else what asks the current device (bf16 support, pinned copies) would ask GPU 0 for cuda:1's job."""
    chosen = []
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    monkeypatch.setattr(torch.cuda, "set_device", chosen.append)
    assert resolve_device("cuda:1") == torch.device("cuda:1") and chosen == [torch.device("cuda:1")]
    assert resolve_device("cuda") == torch.device("cuda") and len(chosen) == 1  # no index: left as it is
    with pytest.raises(ConfigError, match="only 2 CUDA device"):
        resolve_device("cuda:2")


def test_set_threads():
    before = torch.get_num_threads()
    try:
        set_threads(1)
        assert torch.get_num_threads() == 1
        set_threads(2)  # inter-op may already be fixed: must not raise
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    with pytest.raises(ConfigError, match="thread count must be >= 1"):
        set_threads(0)


def test_decoder_channels_sets_the_width_and_survives_a_checkpoint(tmp_path: Path) -> None:
    from g2a.inference import model_from_checkpoint

    narrow = build_model(3, decoder_channels=64)
    widths = {module.out_channels for module in narrow.decoder.modules() if isinstance(module, torch.nn.Conv2d)}
    assert 64 in widths and 256 not in widths
    assert sum(p.numel() for p in narrow.parameters()) < sum(p.numel() for p in build_model(3).parameters())
    config = {"model": {"encoder": "tu-mobilenetv3_small_100", "decoder_channels": 64}}
    path = tmp_path / "N1.pt"
    save_checkpoint(path, narrow.state_dict(), provenance(config=config, num_classes=3, classes=["a", "b", "c"]))
    rebuilt, _ = model_from_checkpoint(path, torch.device("cpu"))
    x = torch.rand(1, 3, 32, 48)
    with torch.inference_mode():
        assert torch.equal(rebuilt(x), narrow.eval()(x))
    with pytest.raises(ConfigError, match="decoder_channels"):
        build_model(3, decoder_channels=100)
