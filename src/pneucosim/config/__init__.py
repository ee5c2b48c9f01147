"""Input: scenario and override formats, their validation, YAML reading and master-side signals.

Pure data: nothing here loads an FMU or fmpy. The checks against the FMUs' model descriptions come
later, in cosim.system.plan.
"""
