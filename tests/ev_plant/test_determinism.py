"""Determinism: the same inputs give bit-identical outputs, in one process and across processes."""
import hashlib
import subprocess
import sys

import numpy as np
import pytest

from ev_plant import laws
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace

# A fresh interpreter runs the same run_once (imported from this module) and prints the digest.
SCRIPT = '''
import sys
from ev_plant.params import load_plant_params
from tests.ev_plant.test_determinism import digest, run_once
print(digest(*run_once(load_plant_params().with_sim(mechanics=sys.argv[1]))))
'''


def run_once(params):
    plant = Plant(params)
    law = laws.vf_sigma_delta(0.0, 10.0, 0.2, 6.5, 10.0, params.sim.ts_s)
    s = plant.advance(law, laws.six_step(7.0),
                      RoadInput.flat(params.tyre, steering_angle_rad=0.05), 300)
    return s.array, plant.state.copy()


def digest(samples, state):
    return hashlib.sha256(samples.tobytes() + state.tobytes()).hexdigest()


def test_same_inputs_bit_identical_in_process(params):
    a_samples, a_state = run_once(params)
    b_samples, b_state = run_once(params)
    assert np.array_equal(a_samples, b_samples) and np.array_equal(a_state, b_state)
    assert a_samples.tobytes() == b_samples.tobytes()


@pytest.mark.parametrize('mechanics', ['motor_only', 'vehicle'])
def test_same_inputs_bit_identical_across_processes(params, mechanics):
    digests = {subprocess.run([sys.executable, '-c', SCRIPT, mechanics], check=True,
                              capture_output=True, text=True).stdout.strip() for _ in range(2)}
    samples, state = run_once(replace(params, sim={'mechanics': mechanics}))
    digests.add(digest(samples, state))
    assert len(digests) == 1
