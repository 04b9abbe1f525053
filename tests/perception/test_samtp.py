"""SAM-TP model: key names/shapes, strict loading, the released format, inference as the authors run it."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from genie.perception import logits_to_traversability
from genie.perception.checkpoint import CheckpointError, load_state_dict_strict, save_checkpoint
from genie.perception.prompt import LearnedPrompt
from genie.perception.samtp import SamTP
from genie.perception.transforms import IMAGENET_MEAN, IMAGENET_STD, postprocess_logits, preprocess
from tests.real_data import corridor_logits, corridor_rgb
from tests.samtp_helpers import expected_keys, randomize_


@pytest.fixture(scope="module")
def model() -> SamTP:
    return randomize_(SamTP(), seed=7).eval()


@pytest.fixture(scope="module")
def small() -> SamTP:
    return randomize_(SamTP(image_size=128), seed=3).eval()


def test_state_dict_matches_the_facts_file(model):
    sd = model.state_dict()
    exp = expected_keys()
    assert len(exp) == 303
    assert list(sd) == [k for k, _ in exp]  # same keys, same order
    assert {k: list(v.shape) for k, v in sd.items()} == dict(exp)
    assert abs(sum(v.numel() for v in sd.values()) / 1e6 - 34.1) < 0.05


def test_strict_loading_lists_missing_unexpected_and_misshaped_keys(model):
    sd = dict(model.state_dict())
    del sd["sam_mask_decoder.iou_token.weight"]
    sd["sam_mask_decoder.pred_obj_score_head.weight"] = torch.zeros(1, 256)
    sd["sam_prompt_encoder.sparse_tokens"] = torch.zeros(3, 256)
    with pytest.raises(CheckpointError) as e:
        load_state_dict_strict(SamTP(), sd, "bad.pt")
    msg = str(e.value)
    assert "1 missing" in msg and "sam_mask_decoder.iou_token.weight" in msg
    assert "1 unexpected" in msg and "pred_obj_score_head.weight" in msg
    assert "1 mis-shaped" in msg and "sam_prompt_encoder.sparse_tokens: file [3, 256] vs model [4, 256]" in msg


def test_released_format_round_trips_bit_exactly(model, tmp_path):
    path = save_checkpoint(model, tmp_path / "samtp.pt")
    raw = torch.load(path, map_location="cpu", weights_only=True)
    assert list(raw) == ["model"] and len(raw["model"]) == 303
    loaded = SamTP.from_checkpoint(path, "cpu")
    for k, v in model.state_dict().items():
        assert torch.equal(v, loaded.state_dict()[k]), k
    # a different seed really differs, so the check above could fail
    other = randomize_(SamTP(), seed=8).state_dict()
    assert not torch.equal(other["image_encoder.trunk.pos_embed"], model.state_dict()["image_encoder.trunk.pos_embed"])


def test_wrong_file_and_plain_sam2_refused_without_allow(tmp_path, model):
    torch.save({"model": {"foo": torch.zeros(1)}}, tmp_path / "junk.pt")
    with pytest.raises(CheckpointError, match="303 missing"):
        SamTP.from_checkpoint(tmp_path / "junk.pt")
    torch.save({"model": _fake_sam21(model)}, tmp_path / "sam21.pt")
    with pytest.raises(CheckpointError, match="plain SAM2"):
        SamTP.from_checkpoint(tmp_path / "sam21.pt")


def _fake_sam21(model: SamTP) -> dict[str, torch.Tensor]:
    """A state dict shaped like sam2.1_hiera_tiny.pt: encoder/decoder + click prompt encoder + memory."""
    sd = {k: v.clone() for k, v in model.state_dict().items() if k.startswith(("image_encoder.", "sam_mask_decoder."))}
    g = torch.Generator().manual_seed(0)
    sd |= {
        "no_mem_embed": torch.randn(1, 1, 256, generator=g),
        "no_mem_pos_enc": torch.randn(1, 1, 256, generator=g),
        "maskmem_tpos_enc": torch.randn(7, 1, 1, 64, generator=g),
        "no_obj_embed_spatial": torch.randn(1, 64, generator=g),
        "obj_ptr_tpos_proj.weight": torch.randn(64, 256, generator=g),
        "obj_ptr_tpos_proj.bias": torch.randn(64, generator=g),
        "sam_prompt_encoder.pe_layer.positional_encoding_gaussian_matrix": torch.randn(2, 128, generator=g),
        "sam_prompt_encoder.no_mask_embed.weight": torch.randn(1, 256, generator=g),
        "sam_mask_decoder.obj_score_token.weight": torch.randn(1, 256, generator=g),
        "memory_attention.layers.0.norm1.weight": torch.ones(256),
    }
    return sd


def test_plain_sam21_checkpoint_is_a_training_start(model, tmp_path, caplog):
    from sam2.modeling.position_encoding import PositionEmbeddingRandom

    sd = _fake_sam21(model)
    torch.save({"model": sd}, tmp_path / "sam21.pt")
    with caplog.at_level(logging.INFO, logger="genie.perception.checkpoint"):
        m = SamTP.from_checkpoint(tmp_path / "sam21.pt", allow_sam2=True)
    assert "learned prompt freshly initialised" in caplog.text
    got = m.state_dict()
    assert torch.equal(
        got["image_encoder.trunk.blocks.11.mlp.layers.1.weight"],
        sd["image_encoder.trunk.blocks.11.mlp.layers.1.weight"],
    )
    assert torch.equal(got["no_mem_embed"], sd["no_mem_embed"])
    assert got["obj_ptr_tpos_proj.weight"].shape == (256, 256)  # SAM2.1's 64-d one does not fit: kept fresh
    pe = PositionEmbeddingRandom(128)
    pe.positional_encoding_gaussian_matrix.copy_(sd["sam_prompt_encoder.pe_layer.positional_encoding_gaussian_matrix"])
    assert torch.allclose(got["sam_prompt_encoder.learned_pe"], pe((64, 64)))
    sd["image_encoder.trunk.blocks.3.attn.qkv.weight"] = torch.zeros(10, 10)  # e.g. a Hiera-small file
    torch.save({"model": sd}, tmp_path / "small.pt")
    with pytest.raises(CheckpointError, match="mis-shaped"):
        SamTP.from_checkpoint(tmp_path / "small.pt", allow_sam2=True)


def test_preprocess_is_resize_then_imagenet_normalisation():
    rgb = np.full((10, 30, 3), (255, 128, 0), np.uint8)
    x = preprocess(rgb, 64)
    assert x.shape == (1, 3, 64, 64) and x.dtype == torch.float32  # aspect not kept, no padding
    want = [(v / 255 - m) / s for v, m, s in zip((255, 128, 0), IMAGENET_MEAN, IMAGENET_STD, strict=True)]
    assert torch.allclose(x[0, :, 5, 5], torch.tensor(want), atol=1e-6)
    grad = np.tile(np.arange(0, 250, 10, dtype=np.uint8)[None, :, None], (4, 1, 3))
    ours = preprocess(grad, 8)[0, 0]
    plain = F.interpolate(torch.from_numpy(grad).permute(2, 0, 1)[None].float() / 255, (8, 8), mode="bilinear")
    assert not torch.allclose(ours, (plain[0, 0] - IMAGENET_MEAN[0]) / IMAGENET_STD[0], atol=1e-3)  # antialias on
    with pytest.raises(ValueError):
        preprocess(rgb.astype(np.float32), 64)


def _reference_logits(model: SamTP, rgb: np.ndarray) -> np.ndarray:
    """The authors' predictor flow written out independently: ToTensor, Resize((1024,1024)), Normalize;
    SAM2Base.forward_image + _prepare_backbone_features (flattened HW×B×C, no_mem_embed added there), the
    neck with its real sine PE, decoder tokens, dynamic multimask via stability by hand, resize to H×W."""
    from sam2.modeling.backbones.image_encoder import FpnNeck
    from sam2.modeling.position_encoding import PositionEmbeddingSine

    neck = FpnNeck(
        PositionEmbeddingSine(256), 256, [768, 384, 192, 96], fpn_top_down_levels=[2, 3], fpn_interp_model="nearest"
    )
    neck.load_state_dict(model.image_encoder.neck.state_dict())
    x = torch.from_numpy(rgb.copy()).permute(2, 0, 1).contiguous().to(torch.float32).div(255)
    x = F.interpolate(x[None], size=(1024, 1024), mode="bilinear", align_corners=False, antialias=True)[0]
    x = x.sub(torch.tensor(IMAGENET_MEAN).view(3, 1, 1)).div(torch.tensor(IMAGENET_STD).view(3, 1, 1))[None]
    dec = model.sam_mask_decoder
    with torch.no_grad():
        fpn, pos = neck(model.image_encoder.trunk(x))
        fpn, pos = fpn[:-1], pos[:-1]  # scalp 1
        fpn[0], fpn[1] = dec.conv_s0(fpn[0]), dec.conv_s1(fpn[1])
        sizes = [(p.shape[-2], p.shape[-1]) for p in pos]
        flat = [f.flatten(2).permute(2, 0, 1) for f in fpn]
        flat[-1] = flat[-1] + model.no_mem_embed
        feats = [f.permute(1, 2, 0).view(1, -1, *s) for f, s in zip(flat, sizes, strict=True)]
        p = model.sam_prompt_encoder
        sparse = p.sparse_mlp(p.sparse_tokens).unsqueeze(0)
        dense = p.dense_conv(p.dense_emb.unsqueeze(0))
        masks, iou, _, _ = dec.predict_masks(feats[-1], p.learned_pe.unsqueeze(0), sparse, dense, False, feats[:-1])
    m0 = masks[0, 0]
    union = int((m0 > -0.05).sum())
    stability = float((m0 > 0.05).sum()) / union if union else 1.0
    chosen = m0 if stability >= 0.98 else masks[0, 1 + int(iou[0, 1:].argmax())]
    out = F.interpolate(chosen[None, None], size=rgb.shape[:2], mode="bilinear", align_corners=False)
    return out[0, 0].numpy()


@pytest.mark.slow
def test_logits_match_the_reference_flow_at_the_input_size(model):
    rgb = np.random.default_rng(1).integers(0, 256, (300, 420, 3), dtype=np.uint8)
    ours = model.predict_logits(rgb)
    assert ours.shape == (300, 420) and ours.dtype == np.float32
    ref = _reference_logits(model, rgb)
    assert np.abs(ours - ref).max() <= 1e-4
    assert ((ours > 0) == (ref > 0)).mean() > 0.999
    t = model.predict(rgb)
    assert np.array_equal(t, logits_to_traversability(ours)) and t.min() >= 0 and t.max() <= 1


def test_points_are_ignored(small):
    rgb = np.random.default_rng(2).integers(0, 256, (96, 128, 3), dtype=np.uint8)
    pts = {"point_coords": np.array([[0, 95], [127, 95], [63, 95]]), "point_labels": np.ones(3)}
    assert np.array_equal(small.predict_logits(rgb, points=pts), small.predict_logits(rgb))
    p = LearnedPrompt(grid=4)
    a, b = p(2), p(2, points=pts)
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])


def test_prompt_uses_exact_gelu_and_a_final_dense_gelu():
    p = LearnedPrompt(grid=4)
    gelus = [m for m in p.modules() if isinstance(m, torch.nn.GELU)]
    assert len(gelus) == 3 and all(g.approximate == "none" for g in gelus)
    assert isinstance(p.dense_conv[-1], torch.nn.GELU)
    _, dense = p(1)
    assert dense.min() >= -0.17  # GELU output bound: the last op really is a GELU


def test_batched_prediction_equals_single_frames(small):
    rng = np.random.default_rng(4)
    frames = [rng.integers(0, 256, (64, 80, 3), dtype=np.uint8), rng.integers(0, 256, (50, 50, 3), dtype=np.uint8)]
    batch = small.predict_logits_batch(frames)
    assert [b.shape for b in batch] == [(64, 80), (50, 50)]
    for f, b in zip(frames, batch, strict=True):
        assert np.allclose(small.predict_logits(f), b, atol=1e-4)
    assert small.predict_batch([]) == []


def test_bf16_autocast_runs_and_returns_float32(small):
    rgb = np.random.default_rng(5).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    small.configure(precision="bf16")
    try:
        out = small.predict_logits(rgb)
    finally:
        small.configure(precision="fp32")
    ref = small.predict_logits(rgb)
    assert out.dtype == np.float32 and out.shape == (64, 64)
    assert np.abs(out - ref).max() < 0.5 * max(1.0, np.abs(ref).max())
    with pytest.raises(ValueError):
        small.configure(precision="int8")


def test_real_fixture_logits_through_predict_give_the_corridor(monkeypatch):
    """The authors' logits for the corridor frame, fed through our post-processing and predict path."""
    rgb = corridor_rgb()
    logits = corridor_logits()
    low = F.interpolate(torch.from_numpy(logits)[None, None], size=(256, 256), mode="area")
    model = SamTP(image_size=128)
    monkeypatch.setattr(model, "low_res_logits", lambda x: (low, torch.ones(1, 1)))
    trav = model.predict(rgb)
    assert trav.shape == (512, 512) and trav.dtype == np.float32
    assert np.allclose(trav, logits_to_traversability(postprocess_logits(low, (512, 512))[0, 0].numpy()))
    mask, ref = trav > 0.5, logits > 0
    assert (mask & ref).sum() / (mask | ref).sum() > 0.97  # the 256×256 round trip keeps the mask
    h, w = mask.shape
    assert mask[h - 5, w // 2] and mask[h - 40 : h, w // 2 - 40 : w // 2 + 40].mean() > 0.95  # ground in front
    assert not mask[: h // 2].any()  # nothing above the horizon: walls and ceiling are not ground
    assert not mask[:, : w // 8].any() and not mask[:, -w // 8 :].any()  # both walls
    cols = np.nonzero(mask)[1]
    assert abs(cols.mean() - w / 2) < w * 0.08 and 0.05 < mask.mean() < 0.2  # a corridor straight ahead


@pytest.mark.gpu
def test_cuda_matches_cpu(small):
    if not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    rgb = np.random.default_rng(6).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    cpu = small.predict_logits(rgb)
    gpu = randomize_(SamTP(image_size=128), seed=3).to("cuda").predict_logits(rgb)
    assert np.abs(cpu - gpu).max() < 1e-2


def test_onnxruntime_variant_matches_eager(small, tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from genie.perception.onnx_runtime import SamTPOnnx

    rgb = np.random.default_rng(9).integers(0, 256, (72, 100, 3), dtype=np.uint8)
    ort_model = SamTPOnnx.from_samtp(small, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.onnx"))) == 1
    assert np.abs(ort_model.predict_logits(rgb) - small.predict_logits(rgb)).max() < 1e-4
    two = ort_model.predict_logits_batch([rgb, rgb[:50]])
    assert [t.shape for t in two] == [(72, 100), (50, 100)]
