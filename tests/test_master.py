"""The master algorithm, tested with small mock FMUs (tests/mock_fmus) before the real ones."""

from __future__ import annotations

import pytest

from orchestrator.errors import ScenarioError
from orchestrator.master import Simulation
from orchestrator.observation import Modifier
from orchestrator.scenario import Component, Connection, Endpoint, Scenario

MS = 1_000_000  # ns


def scenario(mock_fmus, components: dict, connections=(), base_ms=50, algorithm="jacobi", order=(), stop_ms=None) -> Scenario:
    """components: {name: (mock FMU name, step in ms or None, parameters)}."""
    return Scenario(
        name="test",
        components=tuple(Component(n, mock_fmus[f], None if s is None else s * MS, p) for n, (f, s, p) in components.items()),
        connections=tuple(Connection(Endpoint(*a.split(".", 1)), Endpoint(*b.split(".", 1))) for a, b in connections),
        base_step_ns=base_ms * MS,
        algorithm=algorithm,
        order=tuple(order),
        stop_ns=None if stop_ms is None else stop_ms * MS,
    )


def run_steps(sim: Simulation, n: int, probe=None) -> list:
    rows = []
    for _ in range(n):
        sim.step()
        if probe is not None:
            rows.append(probe(sim))
    return rows


def test_time_is_exact_integer_nanoseconds(mock_fmus):
    sim = Simulation(scenario(mock_fmus, {"c": ("Counter", None, {})}))
    sim.initialize()
    run_steps(sim, 500)
    assert sim.time_ns == 25_000_000_000  # 500 x 0.05 s, exactly
    assert sim.get("c", "t_end") == 25.0
    assert sim.get("c", "steps") == 500
    sim.close()


@pytest.mark.parametrize("algorithm, expected_lag", [("jacobi", 0.0), ("gauss-seidel", 0.05)])
def test_jacobi_uses_values_from_the_step_start_gauss_seidel_fresh_ones(mock_fmus, algorithm, expected_lag):
    # Ramp publishes y = t at the end of each step. The counter records the input at its step start t:
    # Jacobi sees y(t) = t; Gauss-Seidel (ramp first) sees the ramp already at t + h.
    sc = scenario(mock_fmus, {"ramp": ("Ramp", None, {}), "c": ("Counter", None, {})}, [("ramp.y", "c.u")],
                  algorithm=algorithm, order=("ramp", "c") if algorithm == "gauss-seidel" else ())
    sim = Simulation(sc)
    sim.initialize()
    seen = run_steps(sim, 10, lambda s: (s.get("c", "t_end") - 0.05, s.get("c", "last_u")))
    for start, u in seen[1:]:
        assert u == pytest.approx(start + expected_lag, abs=1e-12)
    sim.close()


def test_slow_component_steps_with_its_own_step_and_publishes_at_its_end(mock_fmus):
    sc = scenario(
        mock_fmus,
        {"slow": ("Counter", 1000, {}), "fast": ("Counter", None, {})},
        [("slow.steps", "fast.u")],
    )
    sim = Simulation(sc)
    sim.initialize()
    seen = run_steps(sim, 60, lambda s: (s.time_ns, s.get("fast", "last_u"), s.get("slow", "steps")))
    assert sim.get("slow", "step_size") == 1.0 and sim.get("slow", "steps") == 3  # stepped at 0, 1, 2 s
    # The fast counter sees the slow one's output only once the slow step has ended in simulated time.
    for time_ns, fast_saw, _ in seen:
        step_start = time_ns - 50 * MS
        assert fast_saw == step_start // 1_000_000_000
    sim.close()


def test_every_bad_connection_is_refused_at_once_naming_both_ends(mock_fmus):
    sc = scenario(
        mock_fmus,
        {"a": ("Typed", None, {}), "b": ("Typed", None, {}), "c": ("Counter", None, {})},
        [
            ("a.length_out", "b.time_in"),  # m into s
            ("a.count_out", "b.length_in"),  # Integer into Real
            ("a.length_out", "c.u"),
            ("b.length_out", "c.u"),  # c.u fed twice
            ("a.length_in", "b.length_in"),  # input as a source
            ("a.nothing", "b.count_in"),  # unknown variable
            ("ghost.y", "c.u"),  # unknown component
        ],
    )
    with pytest.raises(ScenarioError) as info:
        Simulation(sc)
    text = str(info.value)
    assert "unit 'm' of length_out is not compatible with unit 's' of time_in" in text
    assert "connection a.length_out -> b.time_in" in text
    assert "type Integer of a.count_out does not match Real of b.length_in" in text
    assert "c.u is fed twice: by a.length_out and by b.length_out" in text
    assert "a.length_in is a input, not an output" in text
    assert "component 'a' has no variable 'nothing'" in text
    assert "scenario has no component 'ghost'; 1 connection(s) name it" in text
    assert "7 problems in scenario" in text


def test_bad_parameters_and_steps_are_refused(mock_fmus):
    sc = scenario(mock_fmus, {"r": ("Ramp", 70, {"slope": "steep", "missing": 1.0})})
    with pytest.raises(ScenarioError) as info:
        Simulation(sc)
    text = str(info.value)
    assert "parameter r.slope = 'steep': not a valid Real value" in text
    assert "parameter r.missing: component 'r' has no variable 'missing'" in text
    assert "r: communication step 0.07 s must be a positive integer multiple of the base step 0.05 s" in text


def test_algebraic_loop_is_detected_and_reported(mock_fmus):
    sc = scenario(mock_fmus, {"g1": ("Gain", None, {}), "g2": ("Gain", None, {})}, [("g1.y", "g2.u"), ("g2.y", "g1.u")])
    sim = Simulation(sc)
    assert any("algebraic loop" in w and "g1.u" in w and "g2.y" in w for w in sim.report.warnings)
    sim.close()


def test_no_loop_reported_for_a_chain(mock_fmus):
    sc = scenario(mock_fmus, {"r": ("Ramp", None, {}), "g": ("Gain", None, {})}, [("r.y", "g.u")])
    sim = Simulation(sc)
    assert sim.report.warnings == ()
    sim.close()


def test_gauss_seidel_order_is_derived_from_the_connections(mock_fmus):
    sc = scenario(
        mock_fmus,
        {"c": ("Counter", None, {}), "g": ("Gain", None, {}), "r": ("Ramp", None, {})},
        [("r.y", "g.u"), ("g.y", "c.u")],
        algorithm="gauss-seidel",
    )
    sim = Simulation(sc)
    assert sim.order == ("r", "g", "c")
    sim.close()


def test_parameters_from_the_scenario_are_applied(mock_fmus):
    sc = scenario(mock_fmus, {"r": ("Ramp", None, {"slope": 3.0}), "c": ("Counter", None, {})}, [("r.y", "c.u")])
    sim = Simulation(sc)
    sim.initialize()
    run_steps(sim, 4)
    assert sim.get("r", "y") == pytest.approx(3.0 * 0.2)
    sim.close()


def test_override_bias_and_reset_of_connected_and_free_inputs(mock_fmus):
    sc = scenario(mock_fmus, {"r": ("Ramp", None, {}), "c": ("Counter", None, {}), "free": ("Counter", None, {})},
                  [("r.y", "c.u")])
    sim = Simulation(sc)
    sim.initialize()
    run_steps(sim, 2)
    sim.set_modifier(Endpoint("c", "u"), Modifier("override", 7.0))
    sim.set_modifier(Endpoint("free", "u"), Modifier("bias", 0.5))
    run_steps(sim, 1)
    assert sim.get("c", "last_u") == 7.0 and sim.get("free", "last_u") == 0.5
    sim.set_modifier(Endpoint("c", "u"), Modifier("bias", 100.0))
    run_steps(sim, 1)
    assert sim.get("c", "last_u") == pytest.approx(100.0 + 0.15)
    sim.set_modifier(Endpoint("c", "u"), None)
    sim.set_modifier(Endpoint("free", "u"), None)
    run_steps(sim, 1)
    assert sim.get("c", "last_u") == pytest.approx(0.2) and sim.get("free", "last_u") == 0.0
    sim.close()


def test_every_scenario_algorithm_has_a_master_algorithm():
    from orchestrator.master import ALGORITHM_TYPES
    from orchestrator.scenario import ALGORITHMS

    assert set(ALGORITHM_TYPES) == set(ALGORITHMS)


def test_observers_and_manipulators_never_get_the_simulation(mock_fmus):
    """They see the Observable / Manipulable view: time, step number, variables, readers, modifiers."""
    seen = []

    class Probe:
        def simulation_initialized(self, observable):
            seen.append(observable)
            self.reader = observable.reader([Endpoint("c", "steps")])

        def step_complete(self, observable):
            seen.append((observable.step_number, observable.time_ns, self.reader.read()[0]))

        def step_commencing(self, manipulable):
            seen.append(manipulable)

    sim = Simulation(scenario(mock_fmus, {"c": ("Counter", None, {})}))
    probe = Probe()
    sim.add_observer(probe)
    sim.add_manipulator(probe)
    sim.initialize()
    run_steps(sim, 2)
    sim.close()
    assert not any(isinstance(s, Simulation) for s in seen)
    assert [s for s in seen if isinstance(s, tuple)] == [(1, 50 * MS, 1), (2, 100 * MS, 2)]
