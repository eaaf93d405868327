"""MixView (paper equation and the public code's variant) and the shared ClassMix mask."""

from __future__ import annotations

import pytest
import torch

from g2a.mixview import apply_mask, class_mix_mask, classmix, mixview

IGNORE = 9


def generator(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def random_batch(seed: int, batch: int = 4, num_classes: int = 7, size: tuple[int, int] = (12, 16)):
    g = torch.Generator().manual_seed(seed)
    x_lab = torch.rand(batch, 3, *size, generator=g)
    x_unl = torch.rand(batch, 3, *size, generator=g) + 10.0  # distinguishable from x_lab
    y_lab = torch.randint(0, num_classes, (batch, *size), generator=g)
    y_lab[torch.rand(batch, *size, generator=g) < 0.2] = IGNORE
    y_unl = torch.randint(0, num_classes, (batch, *size), generator=g)
    return x_lab, y_lab, x_unl, y_unl


def classes_of(label: torch.Tensor) -> set[int]:
    return {int(c) for c in torch.unique(label)} - {IGNORE}


def test_mask_covers_exactly_half_of_the_present_classes():
    label = torch.randint(0, 8, (6, 10, 10), generator=generator(1))
    label[0] = label[0] % 3  # 3 classes -> 1 chosen
    label[1][label[1] == 5] = IGNORE  # ignore is not a class
    mask = class_mix_mask(label, IGNORE, generator(2))
    assert mask.dtype == torch.bool and mask.shape == label.shape
    for b in range(label.shape[0]):
        present = classes_of(label[b])
        chosen = classes_of(label[b][mask[b]])
        assert len(chosen) == len(present) // 2
        assert chosen <= present
        for c in chosen:  # every pixel of a chosen class is in the mask, no pixel of another
            assert torch.equal(mask[b][label[b] == c], torch.ones_like(mask[b][label[b] == c]))
        assert not mask[b][label[b] == IGNORE].any()
        assert set(torch.unique(label[b][~mask[b]]).tolist()) - {IGNORE} == present - chosen


def test_single_class_or_only_ignore_gives_empty_mask():
    label = torch.zeros(2, 5, 5, dtype=torch.long)
    label[1] = IGNORE
    label[1, 0, 0] = 3
    assert not class_mix_mask(label, IGNORE, generator()).any()
    assert not class_mix_mask(torch.full((1, 4, 4), IGNORE), IGNORE, generator()).any()


def test_two_classes_choose_one():
    label = torch.tensor([[[0, 0, 1, 1]]])
    mask = class_mix_mask(label, IGNORE, generator())
    assert mask.sum() == 2 and len(set(label[mask].tolist())) == 1


def test_mixview_paper_equation_pixelwise():
    x_lab, y_lab, x_unl, y_unl = random_batch(3)
    x_mix, y_mix = mixview(x_lab, y_lab, x_unl, y_unl, IGNORE, generator(4))
    mask = class_mix_mask(y_unl, IGNORE, generator(4))  # same seed -> same mask
    assert mask.any() and (~mask).any()
    m = mask.unsqueeze(1).expand_as(x_mix)
    assert torch.equal(x_mix[m], x_unl[m]) and torch.equal(x_mix[~m], x_lab[~m])  # x' = m x_i + (1-m) x
    assert torch.equal(y_mix[mask], y_unl[mask]) and torch.equal(y_mix[~mask], y_lab[~mask])
    # ignore pixels of y_hat outside the mask stay ignore; the mask's classes come from y_tilde_i
    assert torch.equal(y_mix[(y_lab == IGNORE) & ~mask], y_lab[(y_lab == IGNORE) & ~mask])
    assert (y_mix == IGNORE).sum() == ((y_lab == IGNORE) & ~mask).sum()
    for b in range(mask.shape[0]):
        assert len(classes_of(y_unl[b][mask[b]])) == len(classes_of(y_unl[b])) // 2
    assert x_mix.dtype == x_lab.dtype and y_mix.dtype == y_lab.dtype


def test_public_code_variant_swaps_the_fill():
    x_lab, y_lab, x_unl, y_unl = random_batch(5)
    x_mix, y_mix = mixview(x_lab, y_lab, x_unl, y_unl, IGNORE, generator(6), variant="public_code")
    mask = class_mix_mask(y_unl, IGNORE, generator(6))  # still built from y_tilde_i's classes
    m = mask.unsqueeze(1).expand_as(x_mix)
    assert torch.equal(x_mix[m], x_lab[m]) and torch.equal(x_mix[~m], x_unl[~m])  # x' = m x + (1-m) x_i
    assert torch.equal(y_mix[mask], y_lab[mask]) and torch.equal(y_mix[~mask], y_unl[~mask])
    with pytest.raises(ValueError, match="variant"):
        mixview(x_lab, y_lab, x_unl, y_unl, IGNORE, generator(), variant="nope")  # type: ignore[arg-type]


def test_same_seed_same_result_other_seed_differs():
    batch = random_batch(7, batch=8)
    a = mixview(*batch, IGNORE, generator(11))
    b = mixview(*batch, IGNORE, generator(11))
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    masks = {tuple(class_mix_mask(batch[3], IGNORE, generator(s)).flatten().tolist()) for s in range(5)}
    assert len(masks) > 1
    other = mixview(*batch, IGNORE, generator(12))
    assert not torch.equal(other[0], a[0]) and not torch.equal(other[1], a[1])


def test_samples_are_mixed_independently():
    x_lab, y_lab, x_unl, y_unl = random_batch(8, batch=6)
    for b in range(6):  # sample b has b + 2 classes: a choice made over the batch's classes would not halve each
        y_unl[b] = y_unl[b] % (b + 2)
    full = mixview(x_lab, y_lab, x_unl, y_unl, IGNORE, generator(9))
    mask = class_mix_mask(y_unl, IGNORE, generator(9))
    for b in range(6):  # each sample's mask: half of its own prediction's classes, whole
        chosen = classes_of(y_unl[b][mask[b]])
        assert len(chosen) == (b + 2) // 2 and chosen <= classes_of(y_unl[b])
        assert torch.equal(torch.isin(y_unl[b], torch.tensor(sorted(chosen))), mask[b])
    same = random_batch(8, batch=6)[3] % 4  # every sample 4 classes: a batch-wide choice would pick one pair for all
    same_mask = class_mix_mask(same, IGNORE, generator(9))
    assert len({frozenset(classes_of(same[b][same_mask[b]])) for b in range(6)}) > 1
    assert torch.equal(full[1][~mask], y_lab[~mask])


def test_classmix_mask_from_a_and_mix_of_a_over_b():
    x_a, y_a, x_b, y_b = random_batch(10)
    x_mix, y_mix = classmix(x_a, x_b, y_a, y_b, IGNORE, generator(12))
    mask = class_mix_mask(y_a, IGNORE, generator(12))
    m = mask.unsqueeze(1).expand_as(x_mix)
    assert torch.equal(x_mix[m], x_a[m]) and torch.equal(x_mix[~m], x_b[~m])
    assert torch.equal(y_mix[mask], y_a[mask]) and torch.equal(y_mix[~mask], y_b[~mask])


def test_apply_mask_mixes_other_maps_and_checks_shapes():
    mask = torch.tensor([[[True, False]]])
    conf = apply_mask(mask, torch.tensor([[[0.9, 0.8]]]), torch.tensor([[[0.1, 0.2]]]))
    assert torch.equal(conf, torch.tensor([[[0.9, 0.2]]]))
    with pytest.raises(ValueError, match="does not fit"):
        apply_mask(mask, torch.zeros(1, 1, 3), torch.zeros(1, 1, 3))
    with pytest.raises(ValueError, match="do not match labels"):
        mixview(torch.zeros(1, 3, 4, 4), torch.zeros(1, 4, 5, dtype=torch.long), torch.zeros(1, 3, 4, 4),
                torch.zeros(1, 4, 4, dtype=torch.long), IGNORE, generator())


def test_cuda_generator_is_refused():
    class FakeGen:
        device = torch.device("cuda")

    with pytest.raises(ValueError, match="CPU"):
        class_mix_mask(torch.zeros(1, 2, 2, dtype=torch.long), IGNORE, FakeGen())  # type: ignore[arg-type]


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_masks_equal_cpu_masks():
    x_lab, y_lab, x_unl, y_unl = random_batch(13)
    cpu = mixview(x_lab, y_lab, x_unl, y_unl, IGNORE, generator(14))
    gpu = mixview(x_lab.cuda(), y_lab.cuda(), x_unl.cuda(), y_unl.cuda(), IGNORE, generator(14))
    assert torch.equal(cpu[0], gpu[0].cpu()) and torch.equal(cpu[1], gpu[1].cpu())
