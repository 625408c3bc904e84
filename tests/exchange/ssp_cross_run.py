"""Run an exported SSP in an independent co-simulation engine and print its recording.

    python ssp_cross_run.py libcosim|ecos FILE.ssp STEP STEPS VAR [VAR ...]
        -> one line "RESULT [[t, v1, v2, ...], ...]" (after every step; VAR as instance.variable)
    python ssp_cross_run.py libcosim|ecos --jobs JOBS.json
        -> one line "RESULT [rows of job 1, rows of job 2, ...]" (JOBS: [{"ssp", "step", "steps", "names"}])

Run in a subprocess by test_exchange_ssp_cross.py, so that a crash in a foreign
engine cannot take the test process down."""
import json
import sys


def libcosim(ssp, step, steps, names):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(ssp, step_size=int(round(step * 1e9)))      # nanoseconds
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}

    def ref(name):
        inst, var = name.split(".", 1)
        for v in ex.slave_variables(slaves[inst]):
            if v.name.decode() == var:
                return slaves[inst], v.reference
        raise KeyError(name)

    refs = [ref(n) for n in names]
    rows = []
    for k in range(steps):
        ex.step()
        rows.append([(k + 1) * step] + [obs.last_real_values(i, [r])[0] for i, r in refs])
    return rows


def ecos(ssp, step, steps, names):
    from ecospy import EcosSimulation

    sim = EcosSimulation(step_size=step, ssp_path=ssp)
    sim.init(parameter_set="initialValues")        # the set name of every exported SSV (ecos applies one named set)
    ids = [n.replace(".", "::", 1) for n in names]
    rows = []
    for _ in range(steps):
        t = sim.step()
        rows.append([t] + [sim.get_real(i) for i in ids])
    sim.terminate()
    return rows


if __name__ == "__main__":
    engine = sys.argv[1]
    run = {"libcosim": libcosim, "ecos": ecos}[engine]
    if sys.argv[2] == "--jobs":             # many SSPs in one process: [{"ssp", "step", "steps", "names"}, ...]
        jobs = json.loads(open(sys.argv[3]).read())
        print("RESULT " + json.dumps([run(j["ssp"], j["step"], j["steps"], j["names"]) for j in jobs]))
    else:
        ssp, step, steps, names = sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), sys.argv[5:]
        print("RESULT " + json.dumps(run(ssp, step, steps, names)))
