"""The one device rule of fmlog: "cpu" (the default everywhere), "cuda", "cuda:N" or "auto", and
"auto" resolves once, here, to cuda when a CUDA device is present and cpu otherwise.

`check_device` validates a device string (its form, and that the CUDA device exists on this
machine) and names `where` (a flag like "--device" or a config field like "OptimizeConfig.device")
in its `ConfigError`; `resolve_device` returns the torch.device. The optimizer, the initializers,
training and the commands' preflight all go through these two.
"""

from __future__ import annotations

from fmlog.errors import ConfigError

DEVICE_CHOICES = "cpu, cuda, cuda:N or auto"


def check_device(device: str, where: str = "device") -> str:
    """`device` if it is cpu, auto, or a CUDA device that exists here; else a ConfigError naming `where`."""
    if device == "auto" or device == "cpu":
        return device
    if not isinstance(device, str) or not (device == "cuda" or device.startswith("cuda:")):
        raise ConfigError(f"{where} {device!r}: allowed {DEVICE_CHOICES}")
    index = device.partition(":")[2]
    if index and not index.isdigit():
        raise ConfigError(f"{where} {device!r}: the device index must be a number (cuda:0)")
    import torch

    if not torch.cuda.is_available():
        raise ConfigError(f"{where} {device}: no CUDA device is available on this machine; use cpu or auto")
    if index and int(index) >= torch.cuda.device_count():
        raise ConfigError(f"{where} {device}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return device


def resolve_device(device: str, where: str = "device"):
    """-> torch.device: "auto" is cuda when available, else cpu; anything else as `check_device` allows."""
    import torch

    if check_device(device, where) == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)
