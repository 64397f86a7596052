"""The models' transformer layers: PyTorch's function and parameter names, a cheaper dropout."""

import pytest
import torch
from torch import nn

from assemblybench.models.transformer import Decoder, Encoder, FastDropout, dropout_mask

D, HEADS, HIDDEN = 32, 4, 64


def torch_encoder(layers: int) -> nn.Module:
    layer = nn.TransformerEncoderLayer(D, HEADS, HIDDEN, 0.1, batch_first=True, norm_first=True)
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


def torch_decoder(layers: int) -> nn.Module:
    return nn.TransformerDecoder(nn.TransformerDecoderLayer(D, HEADS, HIDDEN, 0.1, batch_first=True, norm_first=True), layers)


def same_weights_in_eval_mode(ours: nn.Module, theirs: nn.Module) -> tuple[nn.Module, nn.Module]:
    """Both stacks with our weights (the state-dict keys must agree), in eval mode."""
    assert set(ours.state_dict()) == set(theirs.state_dict())
    theirs.load_state_dict(ours.state_dict())
    return ours.eval(), theirs.eval()


def test_encoder_is_pytorchs_in_eval_mode():
    torch.manual_seed(0)
    ours, theirs = same_weights_in_eval_mode(Encoder(D, HEADS, HIDDEN, 0.1, 2), torch_encoder(2))
    x = torch.randn(3, 7, D)
    padding = torch.zeros(3, 7, dtype=torch.bool)
    padding[0, 4:] = True
    real = ~padding
    torch.testing.assert_close(ours(x, padding)[real], theirs(x, src_key_padding_mask=padding)[real], rtol=1e-5, atol=1e-6)


def test_decoder_is_pytorchs_in_eval_mode():
    torch.manual_seed(1)
    ours, theirs = same_weights_in_eval_mode(Decoder(D, HEADS, HIDDEN, 0.1, 2), torch_decoder(2))
    queries, memory = torch.randn(5, 12, D), torch.randn(5, 9, D)
    padding = torch.zeros(5, 9, dtype=torch.bool)
    padding[:, 6:] = True
    torch.testing.assert_close(ours(queries, memory, padding), theirs(queries, memory, memory_key_padding_mask=padding),
                               rtol=1e-5, atol=1e-6)


def test_training_path_without_drops_equals_the_fused_attention():
    """In training the attention is written out (for its dropout); with a probability that
    rounds to no drop it must give the eval path's values and the same gradients."""
    torch.manual_seed(2)
    layer = Decoder(D, HEADS, HIDDEN, 1e-7, 1)
    queries, memory = torch.randn(4, 12, D, requires_grad=True), torch.randn(4, 9, D)
    padding = torch.zeros(4, 9, dtype=torch.bool)
    padding[1, 3:] = True
    outputs, grads = [], []
    for training in (True, False):
        layer.train(training)
        out = layer(queries, memory, padding)
        (grad,) = torch.autograd.grad(out.square().sum(), queries)
        outputs.append(out)
        grads.append(grad)
    torch.testing.assert_close(outputs[0], outputs[1], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(grads[0], grads[1], rtol=1e-5, atol=1e-5)


def test_dropout_mask_keeps_the_stated_share_and_repeats_under_a_seed():
    torch.manual_seed(3)
    keep, scale = dropout_mask(torch.Size([400, 500]), 0.1, torch.device("cpu"))
    kept = 1 - round(0.1 * 65536) / 65536
    assert scale == pytest.approx(1 / kept)
    assert keep.float().mean().item() == pytest.approx(kept, abs=3e-3)  # 200,000 draws: sd 7e-4
    # every 16-bit lane of the random words is used, none biased: rows of 4 lanes keep alike
    lanes = keep.flatten()[: 200_000].view(-1, 4).float().mean(0)
    assert torch.allclose(lanes, torch.full((4,), kept), atol=6e-3)
    torch.manual_seed(3)
    again, _ = dropout_mask(torch.Size([400, 500]), 0.1, torch.device("cpu"))
    assert torch.equal(keep, again)


def test_fast_dropout_is_an_inverted_dropout():
    torch.manual_seed(4)
    drop = FastDropout(0.25)
    x = torch.ones(1000, 100, requires_grad=True)
    out = drop(x)
    scale = 65536 / (65536 - 16384)
    assert all(v == 0.0 or v == pytest.approx(scale) for v in out.unique().tolist())
    assert out.mean().item() == pytest.approx(1.0, abs=0.02)
    out.sum().backward()
    assert torch.equal(x.grad, out.detach())  # the gradient passes exactly where the value does
    drop.eval()
    assert drop(x) is x
    with pytest.raises(ValueError, match="outside"):
        FastDropout(1.0)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_dropout_mask_on_cuda_keeps_the_stated_share():
    torch.manual_seed(5)
    keep, _ = dropout_mask(torch.Size([400, 500]), 0.1, torch.device("cuda"))
    assert keep.device.type == "cuda"
    assert keep.float().mean().item() == pytest.approx(1 - round(0.1 * 65536) / 65536, abs=3e-3)
