"""Build an example FMU: compile MODEL.c (pi_speed: a PI speed controller; six_step: a
switching law) with the system C compiler against the FMI 2.0 headers fmpy ships, and zip it
with MODEL.xml as its modelDescription.xml (FMI 2.0 co-simulation).

    python examples/fmu/build_fmu.py MODEL OUT.fmu [--model-exchange-only]

``--model-exchange-only`` writes a description that offers model exchange only (the rig
refuses such a unit: a test of that error). Needs gcc (or $CC) and fmpy.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODELS = ('pi_speed', 'six_step')


def build(model: str, out: Path, model_exchange_only: bool = False) -> Path:
    """The FMU of ``model`` at ``out``; returns it."""
    import fmpy
    if model not in MODELS:
        raise ValueError(f'model must be one of {MODELS}, got {model!r}')
    headers = Path(fmpy.__file__).parent / 'c-code'
    description = (HERE / f'{model}.xml').read_text()
    if model_exchange_only:
        description = description.replace(f'<CoSimulation modelIdentifier="{model}"',
                                          f'<ModelExchange modelIdentifier="{model}"')
    with tempfile.TemporaryDirectory() as tmp:
        lib = Path(tmp) / f'{model}.so'
        # no floating-point contraction: the law's products and sums in the order written,
        # as the rig's own loops compute them
        subprocess.run([os.environ.get('CC', 'gcc'), '-shared', '-fPIC', '-O2',
                        '-ffp-contract=off', '-std=c99', '-Wall', '-Werror',
                        '-Wno-unused-parameter', f'-I{headers}', f'-I{HERE}',
                        str(HERE / f'{model}.c'), '-lm', '-o', str(lib)], check=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, 'w') as z:
            z.writestr('modelDescription.xml', description)
            z.write(lib, f'binaries/linux64/{model}.so')
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('model', choices=MODELS)
    ap.add_argument('out', type=Path)
    ap.add_argument('--model-exchange-only', action='store_true')
    args = ap.parse_args(argv)
    print(build(args.model, args.out, args.model_exchange_only))
    return 0


if __name__ == '__main__':
    sys.exit(main())
