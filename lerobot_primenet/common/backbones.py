"""Backbones shared by PrimeNet and every baseline of the plugin.

A comparison between methods must differ only in the method, so all of them build their networks from
:class:`PolicyNetwork`: a frame-stack encoder (flattened state history and a small CNN per camera on
the channel-stacked image history, as in CILRS / the paper), an MLP trunk and a linear action head.
An optional extra vector (PrimeNet's priming variable zeta) can join at one of three depths.

Shapes (B = batch, F = frames in the stack, D = state dim, C/H/W = image channels/height/width):
    frames[state_key]: (B, F, D)      frames[image_key]: (B, F, C, H, W)
    fusion_input: (B, Z)              output action: (B, A), hiddens: list of (B, hidden_dims[i])
"""

from __future__ import annotations

import torch
from lerobot.configs import FeatureType, PolicyFeature
from torch import Tensor, nn

FUSION_STAGES = ("early", "middle", "late", "output")


def module_key(feature_key: str) -> str:
    """nn.ModuleDict keys may not contain dots; feature keys do (``observation.images.top``)."""
    return feature_key.replace(".", "__")


class ImageEncoder(nn.Module):
    """Small CNN (Nature-DQN style): (B, C_in, H, W) -> (B, feature_dim). Trained from scratch."""

    def __init__(
        self, in_channels: int, height: int, width: int, channels: tuple[int, ...], feature_dim: int
    ):
        super().__init__()
        kernels, strides = (8, 4, 3), (4, 2, 1)
        layers: list[nn.Module] = []
        previous = in_channels
        for i, out in enumerate(channels):
            kernel = kernels[i] if i < len(kernels) else 3
            stride = strides[i] if i < len(strides) else 1
            layers += [nn.Conv2d(previous, out, kernel, stride), nn.ReLU()]
            previous = out
        self.convs = nn.Sequential(*layers, nn.Flatten())
        with torch.no_grad():
            try:
                flat = self.convs(torch.zeros(1, in_channels, height, width)).shape[-1]
            except RuntimeError as e:
                raise ValueError(
                    f"Images of {height}x{width} are too small for the CNN encoder with channels {channels}: {e}"
                ) from e
        self.project = nn.Sequential(nn.Linear(flat, feature_dim), nn.ReLU())

    def forward(self, images: Tensor) -> Tensor:
        return self.project(self.convs(images))


class ResNetEncoder(nn.Module):
    """torchvision ResNet-18/34 on channel-stacked frames: (B, C_in, H, W) -> (B, feature_dim).

    The first convolution takes ``in_channels`` (frames x channels, plus any early-fusion planes). With
    ``pretrained_weights`` (a torchvision weights name, e.g. "ResNet18_Weights.IMAGENET1K_V1", which
    torchvision downloads unless cached) the RGB filters of the first convolution are tiled over the
    stacked frames and divided by their number, and extra channels start at zero.
    """

    def __init__(self, arch: str, in_channels: int, feature_dim: int, pretrained_weights: str | None = None):
        super().__init__()
        import torchvision

        if arch not in ("resnet18", "resnet34"):
            raise ValueError(f"Unknown ResNet {arch!r}; choose resnet18 or resnet34.")
        net = getattr(torchvision.models, arch)(weights=pretrained_weights)
        rgb = net.conv1.weight.data  # (64, 3, 7, 7)
        net.conv1 = nn.Conv2d(in_channels, 64, kernel_size=7, stride=2, padding=3, bias=False)
        if pretrained_weights:
            frames = in_channels // 3
            with torch.no_grad():
                net.conv1.weight.zero_()
                net.conv1.weight[:, : 3 * frames] = rgb.repeat(1, frames, 1, 1) / max(frames, 1)
        net.fc = nn.Identity()
        self.net = net
        self.project = nn.Sequential(nn.Linear(512, feature_dim), nn.ReLU())

    def forward(self, images: Tensor) -> Tensor:
        return self.project(self.net(images))


IMAGE_BACKBONES = ("small_cnn", "resnet18", "resnet34")


def make_image_encoder(
    backbone: str,
    in_channels: int,
    height: int,
    width: int,
    channels: tuple[int, ...],
    feature_dim: int,
    pretrained_weights: str | None = None,
) -> nn.Module:
    """The image encoder named by ``backbone``: the small CNN (default) or a torchvision ResNet."""
    if backbone == "small_cnn":
        if pretrained_weights:
            raise ValueError("The small CNN has no pretrained weights; use image_backbone=resnet18/resnet34.")
        return ImageEncoder(in_channels, height, width, channels, feature_dim)
    if backbone in ("resnet18", "resnet34"):
        return ResNetEncoder(backbone, in_channels, feature_dim, pretrained_weights)
    raise ValueError(f"Unknown image backbone {backbone!r}; choose one of {list(IMAGE_BACKBONES)}.")


class FrameStackEncoder(nn.Module):
    """Encodes a stack of F frames of every observation feature into one feature vector.

    State-like features are flattened over frames; each camera's frames are stacked on the channel axis
    and fed to its own image encoder (the small CNN or a ResNet, ``image_backbone``). ``early_dim`` > 0 reserves room for a vector joining the raw inputs: it is
    broadcast as constant image planes into every CNN, or appended to the state vector when there is no
    camera.
    """

    def __init__(
        self,
        features: dict[str, PolicyFeature],
        n_frames: int,
        image_channels: tuple[int, ...],
        image_feature_dim: int,
        early_dim: int = 0,
        image_backbone: str = "small_cnn",
        pretrained_weights: str | None = None,
    ):
        super().__init__()
        self.state_keys = [k for k, ft in features.items() if ft.type is not FeatureType.VISUAL]
        self.image_keys = [k for k, ft in features.items() if ft.type is FeatureType.VISUAL]
        self.early_dim = early_dim
        self.cnns = nn.ModuleDict()
        for key in self.image_keys:
            c, h, w = features[key].shape
            self.cnns[module_key(key)] = make_image_encoder(
                image_backbone,
                n_frames * c + early_dim,
                h,
                w,
                tuple(image_channels),
                image_feature_dim,
                pretrained_weights,
            )
        state_dim = sum(n_frames * features[k].shape[0] for k in self.state_keys)
        self.out_dim = state_dim + len(self.image_keys) * image_feature_dim
        if early_dim and not self.image_keys:
            self.out_dim += early_dim

    def forward(self, frames: dict[str, Tensor], early: Tensor | None = None) -> Tensor:
        parts = [frames[key].flatten(1) for key in self.state_keys]
        if early is not None and not self.image_keys:
            parts.append(early)
        for key in self.image_keys:
            images = frames[key].flatten(1, 2)  # (B, F, C, H, W) -> (B, F*C, H, W)
            if early is not None:
                planes = early[:, :, None, None].expand(-1, -1, *images.shape[-2:])
                images = torch.cat([images, planes.to(images.dtype)], dim=1)
            parts.append(self.cnns[module_key(key)](images))
        return torch.cat(parts, dim=-1)


class PolicyNetwork(nn.Module):
    """Frame-stack encoder -> MLP trunk -> linear action head.

    ``fusion_dim`` > 0 adds an extra input vector that joins at ``fusion_stage``: "early" (raw inputs),
    "middle" (the encoder's output, i.e. the trunk's input), "late" (the last hidden features, i.e.
    the head's input) or "output" (the head's action-sized output: ``[head(h), extra]`` goes through
    one more linear layer, ``output_fusion``, to the final action). ``forward`` also returns every hidden activation so that callers can use
    intermediate features (PrimeNet's "zeta from early/late features" ablation).
    """

    def __init__(
        self,
        features: dict[str, PolicyFeature],
        n_frames: int,
        action_dim: int,
        hidden_dims: tuple[int, ...],
        image_channels: tuple[int, ...],
        image_feature_dim: int,
        fusion_dim: int = 0,
        fusion_stage: str = "late",
        image_backbone: str = "small_cnn",
        pretrained_weights: str | None = None,
    ):
        super().__init__()
        if fusion_stage not in FUSION_STAGES:
            raise ValueError(f"Unknown fusion stage {fusion_stage!r}; choose one of {list(FUSION_STAGES)}.")
        self.fusion_dim = fusion_dim
        self.fusion_stage = fusion_stage
        early_dim = fusion_dim if fusion_stage == "early" else 0
        self.encoder = FrameStackEncoder(
            features,
            n_frames,
            image_channels,
            image_feature_dim,
            early_dim,
            image_backbone,
            pretrained_weights,
        )
        previous = self.encoder.out_dim + (fusion_dim if fusion_stage == "middle" else 0)
        self.trunk = nn.ModuleList()
        for size in hidden_dims:
            self.trunk.append(nn.Sequential(nn.Linear(previous, size), nn.ReLU()))
            previous = size
        self.head = nn.Linear(previous + (fusion_dim if fusion_stage == "late" else 0), action_dim)
        if fusion_dim and fusion_stage == "output":
            self.output_fusion = nn.Linear(action_dim + fusion_dim, action_dim)

    def trunk_features(
        self, frames: dict[str, Tensor], fusion_input: Tensor | None = None
    ) -> tuple[Tensor, list[Tensor]]:
        """The head's input before any late or output fusion (the trunk's last features, or the encoder's
        output without a trunk) and every hidden activation. ``fusion_input`` is used here only by the
        early and middle stages."""
        x = self.encoder(frames, fusion_input if self.fusion_stage == "early" else None)
        if fusion_input is not None and self.fusion_stage == "middle":
            x = torch.cat([x, fusion_input], dim=-1)
        hiddens = []
        for layer in self.trunk:
            x = layer(x)
            hiddens.append(x)
        return x, hiddens

    def final_layer(self) -> nn.Linear:
        """The layer that outputs the action: ``output_fusion`` for the output stage, else the head."""
        return self.output_fusion if hasattr(self, "output_fusion") else self.head

    def forward(
        self, frames: dict[str, Tensor], fusion_input: Tensor | None = None
    ) -> tuple[Tensor, list[Tensor]]:
        if (fusion_input is None) != (self.fusion_dim == 0):
            raise ValueError(
                f"This network was built with fusion_dim={self.fusion_dim}; "
                f"fusion_input {'is missing' if fusion_input is None else 'was not expected'}."
            )
        x, hiddens = self.trunk_features(frames, fusion_input)
        if fusion_input is not None and self.fusion_stage == "late":
            x = torch.cat([x, fusion_input], dim=-1)
        out = self.head(x)
        if fusion_input is not None and self.fusion_stage == "output":
            out = self.output_fusion(torch.cat([out, fusion_input], dim=-1))
        return out, hiddens


def make_mlp(in_dim: int, hidden_dims: tuple[int, ...], out_dim: int) -> nn.Sequential:
    """Plain ReLU MLP for the methods' auxiliary heads (KeyFrame's APM, FCA's adversary)."""
    layers: list[nn.Module] = []
    for size in hidden_dims:
        layers += [nn.Linear(in_dim, size), nn.ReLU()]
        in_dim = size
    return nn.Sequential(*layers, nn.Linear(in_dim, out_dim))


def leaky_mlp(in_dim: int, hidden_dims: tuple[int, ...], out_dim: int, slope: float = 0.2) -> nn.Sequential:
    """LeakyReLU MLP for FCA's adversary and KeyFrame's APM, the activation of both authors' modules.
    Same layer indices as :func:`make_mlp`, which these heads used
    before, so their parameter names in checkpoints are unchanged."""
    layers: list[nn.Module] = []
    for size in hidden_dims:
        layers += [nn.Linear(in_dim, size), nn.LeakyReLU(slope)]
        in_dim = size
    return nn.Sequential(*layers, nn.Linear(in_dim, out_dim))
