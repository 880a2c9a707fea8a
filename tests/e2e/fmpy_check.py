"""FMPy on the exported engine FMUs (driven by tests/e2e/export_fmu.rs).

usage: fmpy_check.py <fmi2.fmu> <fmi3.fmu> <mpcgen trajectory.csv> <euler step [s]>

Validates both FMUs, simulates the FMI 2 one open loop on the snap
acceleration (PLA 0 % until 1 s, 100 % at 1.5 s, linear between; the command
held at 50 mil) with FMPy's fixed-step explicit Euler, and prints one JSON
line: the validation messages, and per column the largest difference from
mpcgen's trajectory at its 50 Hz samples and the column's span.
"""
import json
import sys

import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

fmi2, fmi3, csv, step = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
reference = np.genfromtxt(csv, delimiter=',', names=True)
pla = np.array([(0.0, 0.0), (1.0, 0.0), (1.5, 100.0), (60.0, 100.0)],
               dtype=[('time', np.float64), ('pla_pct', np.float64)])
# Euler takes one step per output interval: record every step, compare every 20 ms
result = simulate_fmu(fmi2, solver='Euler', step_size=step, output_interval=step, stop_time=60.0,
                      input=pla, record_events=False, start_values={'uact_cmd_mil': 50.0},
                      output=['xn2_rpm', 't5_k', 'clr_mil'])
every = int(round(0.02 / step))
sampled = result[::every]
columns = {'xn2_rpm': 'xn2_rpm', 't5_k': 't5_k', 'clr_mil': 'clr_mil'}
errors = {ours: float(np.max(np.abs(sampled[ours] - reference[theirs]))) for ours, theirs in columns.items()}
spans = {ours: float(np.ptp(reference[theirs])) for ours, theirs in columns.items()}
times_agree = bool(np.allclose(sampled['time'], reference['t_s'], atol=1e-9))
print(json.dumps({
    'validate_fmi2': validate_fmu(fmi2),
    'validate_fmi3': validate_fmu(fmi3),
    'samples': int(len(sampled)) if times_agree else -1,
    'max_abs_error': errors,
    'span': spans,
}))
