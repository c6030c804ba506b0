"""Build pi_speed.fmu: compile pi_speed.c with the system C compiler against the FMI 2.0
headers fmpy ships, and zip it with its modelDescription.xml (FMI 2.0 co-simulation).

    python examples/fmu_pi_speed/build_fmu.py OUT.fmu [--model-exchange-only]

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
MODEL = 'pi_speed'


def build(out: Path, model_exchange_only: bool = False) -> Path:
    """The FMU at ``out``; returns it."""
    import fmpy
    headers = Path(fmpy.__file__).parent / 'c-code'
    description = (HERE / 'modelDescription.xml').read_text()
    if model_exchange_only:
        description = description.replace(
            f'<CoSimulation modelIdentifier="{MODEL}"',
            f'<ModelExchange modelIdentifier="{MODEL}"')
    with tempfile.TemporaryDirectory() as tmp:
        lib = Path(tmp) / f'{MODEL}.so'
        # no floating-point contraction: the law's products and sums in the order written,
        # as the rig's own PI computes them
        subprocess.run([os.environ.get('CC', 'gcc'), '-shared', '-fPIC', '-O2',
                        '-ffp-contract=off', '-std=c99', '-Wall', '-Werror',
                        '-Wno-unused-parameter', f'-I{headers}', str(HERE / f'{MODEL}.c'),
                        '-o', str(lib)], check=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, 'w') as z:
            z.writestr('modelDescription.xml', description)
            z.write(lib, f'binaries/linux64/{MODEL}.so')
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('out', type=Path)
    ap.add_argument('--model-exchange-only', action='store_true')
    args = ap.parse_args(argv)
    print(build(args.out, args.model_exchange_only))
    return 0


if __name__ == '__main__':
    sys.exit(main())
