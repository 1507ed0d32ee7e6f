"""3-D frame parts: beam theory as the oracle of the elements, the assembled FE model as
the truth of IBS with 12 interface pairs, and ``couple(..., outputs=)``."""

import itertools

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import brentq

from pyibs import ImpactTest, ImpulseResponse, couple
from pyibs.io import read_uff, write_uff
from pyibs.models import (
    DIRECTIONS,
    EN_AW_7075,
    STEEL,
    Material,
    Member,
    Section,
    bending_matrices,
    dof_label,
    frame,
    frame_and_beam,
    frame_nodes,
    newmark_irf,
    newmark_response,
    node_labels,
    poisson_ratio,
    primal_assembly,
)

from conftest import DT, hertz_pulse
from tolerance import formula_bound, newmark_run_ld, rel_err, roundoff_bound

SQUARE = Section.rectangle(0.02, 0.01)


def _shear_modulus(material):
    return material.E / (2 * (1 + poisson_ratio(material)))


# ------------------------------------------------------------------------- elements
def test_bending_element_is_the_closed_form_timoshenko_element(roundoff):
    # Przemieniecki, Theory of Matrix Structural Analysis (1968), §5.6: the shear-flexible
    # beam, k = EI / ((1 + Φ) L³) [12, 6L, −12, 6L; 6L, (4 + Φ) L², −6L, (2 − Φ) L²; …]
    length, ei, kga = 0.07, 3.1, 2.0e5
    phi = 12 * ei / (kga * length**2)
    L = length
    closed = (
        ei
        / ((1 + phi) * L**3)
        * np.array(
            [
                [12, 6 * L, -12, 6 * L],
                [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
                [-12, -6 * L, 12, -6 * L],
                [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2],
            ]
        )
    )
    k, m = bending_matrices(L, ei, kga, 1.3, 0.0)
    # five-point quadrature of quadratic integrands: sums of ~10 products per entry,
    # against a closed form of ~6 roundings; entries of one sign per term
    scale = np.abs(closed).max()
    roundoff.check(np.abs(k - closed).max() / scale, formula_bound(16, computations=2), "k")
    # the κ → ∞ limit is the Euler–Bernoulli (Hermite) element, consistent mass ρAL/420 […]
    k_eb, m_eb = bending_matrices(L, ei, None, 1.3, 0.0)
    hermite = (
        1.3
        * L
        / 420
        * np.array(
            [
                [156, 22 * L, 54, -13 * L],
                [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                [54, 13 * L, 156, -22 * L],
                [-13 * L, -3 * L**2, -22 * L, 4 * L**2],
            ]
        )
    )
    roundoff.check(
        np.abs(m_eb - hermite).max() / np.abs(hermite).max(),
        formula_bound(16, computations=2),
        "m",
    )
    k_stiff, _ = bending_matrices(L, ei, kga * 1e12, 1.3, 0.0)
    # Φ = 1e-12 Φ₀: the Timoshenko element differs from Hermite's by O(Φ), not round-off
    assert rel_err(k_stiff, k_eb) < 10 * phi * 1e-12
    assert rel_err(k, k_eb) > 0.1 * phi  # the shear flexibility is there
    assert np.allclose(m, m.T, rtol=0, atol=0) and np.allclose(k, k.T, rtol=0, atol=0)


def _static(model, loads):
    """Static displacements at every label; and the same solve in float32."""
    f = np.zeros(len(model.labels))
    for lab, value in loads.items():
        f[model.labels.index(lab)] = value
    p = model.observe.T @ f
    q = np.linalg.solve(model.K, p)
    q32 = np.linalg.solve(model.K.astype(np.float32), p.astype(np.float32)).astype(float)
    labels = model.labels
    return (
        dict(zip(labels, model.observe @ q, strict=True)),
        dict(zip(labels, model.observe @ q32, strict=True)),
    )


@pytest.mark.parametrize("theory", ["timoshenko", "euler-bernoulli"])
def test_cantilever_tip_deflection_equals_beam_theory(theory, roundoff):
    # a cantilever along a skew axis, loaded across it at its tip through a rigid offset
    # arm: beam theory gives the tip's deflection, rotation and the arm's motion
    axis = np.array([2.0, 1.0, 2.0]) / 3.0
    up = np.cross(axis, [0.0, 0.0, 1.0])
    up /= np.linalg.norm(up)  # local z, horizontal
    length, arm, force = 0.5, 0.03, 10.0
    tip = length * axis
    offset = tip + arm * up
    model = frame(
        "C",
        {1: (0.0, 0.0, 0.0), 2: tuple(tip), 3: tuple(offset)},
        [Member(1, 2, 5, up=tuple(up))],
        material=EN_AW_7075,
        section=SQUARE,
        theory=theory,
        links=[(2, 3)],
        fixed=node_labels("C", 1),
    )
    y_dir = np.cross(up, axis)  # local y
    E, G = EN_AW_7075.E, _shear_modulus(EN_AW_7075)
    # the force along local y at the arm's end: a force at the tip and a torque −arm·P
    loads = {lab: force * y_dir[k] for k, lab in enumerate(node_labels("C", 3)[:3])}
    disp, disp32 = _static(model, loads)
    shear = (
        0.0 if theory == "euler-bernoulli" else force * length / (SQUARE.kappa * G * SQUARE.area)
    )
    deflection = force * length**3 / (3 * E * SQUARE.iz) + shear
    twist = -arm * force * length / (G * SQUARE.torsion)
    rotation_z = force * length**2 / (2 * E * SQUARE.iz)  # about local z
    u_tip = np.array([disp[dof_label("C", 2, d)] for d in DIRECTIONS[:3]])
    theta = np.array([disp[dof_label("C", 2, d)] for d in DIRECTIONS[3:]])
    u_arm = np.array([disp[dof_label("C", 3, d)] for d in DIRECTIONS[:3]])
    expected_tip = deflection * y_dir
    expected_theta = twist * axis + rotation_z * up
    expected_arm = expected_tip + np.cross(expected_theta, arm * up)
    # the solve errs by κ(K) u normwise (Higham §7.1); the closed forms by a few roundings
    kappa = np.linalg.cond(model.K)
    bound = roundoff_bound(kappa, model.n_coords) + formula_bound(12)
    for what, got, want in (
        ("tip", u_tip, expected_tip),
        ("rotation", theta, expected_theta),
        ("arm", u_arm, expected_arm),
    ):
        roundoff.check(rel_err(got, want), bound, what)
    arm32 = np.array([disp32[dof_label("C", 3, d)] for d in DIRECTIONS[:3]])
    roundoff.fails_in_float32(rel_err(arm32, expected_arm), bound, "float32 solve")


def _frequencies(model) -> np.ndarray:
    return np.sqrt(sla.eigh(model.K, model.M, eigvals_only=True)) / (2 * np.pi)


def _cantilever(n, theory="euler-bernoulli", section=SQUARE, length=0.5):
    return frame(
        "C",
        {1: (0.0, 0.0, 0.0), 2: (length, 0.0, 0.0)},
        [(1, 2, n)],
        material=EN_AW_7075,
        section=section,
        theory=theory,
        fixed=node_labels("C", 1),
    )


def test_cantilever_frequencies_converge_to_beam_theory():
    # Euler–Bernoulli cantilever: β L solves cos βL cosh βL = −1, f = (βL)² / (2π L²) √(EI/ρA)
    length, mat = 0.5, EN_AW_7075
    roots = [brentq(lambda b: np.cos(b) * np.cosh(b) + 1, lo, lo + 2) for lo in (1.0, 4.0)]
    exact = {
        "bending": [
            r**2 / (2 * np.pi * length**2) * np.sqrt(mat.E * SQUARE.iy / (mat.rho * SQUARE.area))
            for r in roots
        ]
    }
    # torsion of a circular bar, fixed–free: f = 1/(4L) √(GJ / (ρ I_p)), J = I_p
    circle = Section.circle(0.02)
    exact["torsion"] = [np.sqrt(_shear_modulus(mat) / mat.rho) / (4 * length)]
    errors = {"bending": [], "torsion": []}
    for n in (4, 8):
        # local y is the 20 mm side: the first two bending modes about local y are the
        # 1st and 3rd frequencies (about local z they are twice as high)
        f = _frequencies(_cantilever(n))
        errors["bending"].append(np.array([f[0], f[2]]) / exact["bending"] - 1)
        # the circle's first torsion mode: above its first three bending pairs
        ft = _frequencies(_cantilever(2 * n, section=circle))
        torsion = ft[np.argmin(np.abs(ft - exact["torsion"][0]))]
        errors["torsion"].append(np.array([torsion / exact["torsion"][0] - 1]))
    for kind, (coarse, fine) in errors.items():
        # consistent mass is a Rayleigh–Ritz method: frequencies converge from above,
        # bending as h⁴ (cubic Hermite), torsion as h² (linear)
        assert np.all(coarse > 0) and np.all(fine > 0), kind
        order = np.log2(coarse / fine)
        assert np.all(order > (3.5 if kind == "bending" else 1.8)), (kind, order)
    assert errors["bending"][1][0] < 1e-5 and errors["torsion"][1][0] < 1e-3


def _timoshenko_simply_supported(mat, section, length) -> float:
    """Lowest root of the Timoshenko frequency equation of a simply supported beam, mode 1
    (Timoshenko, Vibration Problems in Engineering, §5.17; w = sin kx, ψ = cos kx)."""
    k = np.pi / length
    E, G, rho = mat.E, _shear_modulus(mat), mat.rho
    A, inertia, kga = section.area, section.iy, section.kappa * G * section.area
    # (κGA k² − ρA ω²)(EI k² + κGA − ρI ω²) − (κGA k)² = 0, a quadratic in ω²
    a = rho * A * rho * inertia
    b = -(kga * k**2 * rho * inertia + rho * A * (E * inertia * k**2 + kga))
    c = kga * k**2 * E * inertia * k**2
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return float(np.sqrt(w2) / (2 * np.pi))


@pytest.mark.parametrize("slenderness", [5, 50])
def test_timoshenko_and_euler_bernoulli_part_ways_as_the_beam_gets_stocky(slenderness):
    diameter = 0.02
    length = slenderness * diameter
    circle = Section.circle(diameter)
    support = [dof_label("S", 1, d) for d in ("+X", "+Y", "+Z", "+RX")]
    support += [dof_label("S", 2, d) for d in ("+Y", "+Z")]
    f = {"timoshenko": [], "euler-bernoulli": []}
    for theory, n in itertools.product(f, (8, 16)):
        model = frame(
            "S",
            {1: (0.0, 0.0, 0.0), 2: (length, 0.0, 0.0)},
            [(1, 2, n)],
            material=STEEL,
            section=circle,
            theory=theory,
            fixed=support,
        )
        f[theory].append(_frequencies(model)[0])  # the first bending pair (circle)
    mat = STEEL
    euler = (np.pi / length) ** 2 * np.sqrt(mat.E * circle.iy / (mat.rho * circle.area))
    euler /= 2 * np.pi
    timoshenko = _timoshenko_simply_supported(mat, circle, length)
    # both elements converge from above to their own theory, at least quadratically
    mesh = 0.0  # the FE frequencies' own discretisation errors, measured
    for theory, exact in (("timoshenko", timoshenko), ("euler-bernoulli", euler)):
        coarse, fine = np.array(f[theory]) / exact - 1
        mesh += fine
        assert 0 < fine < coarse and np.log2(coarse / fine) > 1.8, (theory, coarse, fine)
        assert fine < 2e-4, (theory, fine)
    # shear and rotary inertia soften a stocky beam, to first order by
    # ½ (π r / L)² (1 + E / (κ G)) with r² = I / A (Timoshenko, §5.17): a slender beam is
    # Euler–Bernoulli's, a stocky one is not, and the FE frequencies say the same
    first = 0.5 * (np.pi / length) ** 2 * circle.iy / circle.area
    first *= 1 + mat.E / (circle.kappa * _shear_modulus(mat))
    ratio = timoshenko / euler
    assert abs(ratio - (1 - first)) < 3 * first**2, (ratio, first)
    ratio = f["timoshenko"][1] / f["euler-bernoulli"][1]
    assert abs(ratio - (1 - first)) < 3 * first**2 + 2 * mesh, (ratio, first, mesh)
    assert first > 0.04 if slenderness == 5 else first < 1e-3


# ----------------------------------------------------------------- rigid body, labels
def test_rigid_motion_passes_the_links_and_the_mass_is_the_parts():
    asm = frame_and_beam(n_elements=2)
    densities = {
        "A": (EN_AW_7075.rho * 0.03 * 0.01, 0.7),
        "B": (STEEL.rho * np.pi * 0.008**2, 0.5),
    }
    for model in asm.models:
        name = model.labels[0].split(":")[0]
        nodes = asm.nodes[name]
        rigid = np.zeros((len(model.labels), 6))
        for k, lab in enumerate(model.labels):
            node = int(lab.split(":")[1].rstrip("+-RXYZ"))
            d = DIRECTIONS.index(lab.split(":")[1][len(str(node)) :])
            for mode in range(6):
                move, turn = np.zeros(3), np.zeros(3)
                (move if mode < 3 else turn)[mode % 3] = 1.0
                u = np.r_[move + np.cross(turn, nodes[node]), turn]
                rigid[k, mode] = u[d]
        q = np.linalg.lstsq(model.observe, rigid, rcond=None)[0]
        # slaves follow their masters rigidly: u = u_m + θ × r, two products and a sum
        scale = np.abs(rigid).max()
        assert np.abs(model.observe @ q - rigid).max() <= formula_bound(4) * scale
        # translations carry the whole mass: ρ A L summed over the consistent mass
        mass = np.einsum("ki,kl,li->i", q[:, :3], model.M, q[:, :3])
        terms = np.einsum("ki,kl,li->i", np.abs(q[:, :3]), np.abs(model.M), np.abs(q[:, :3]))
        rho_a, length = densities[name]
        expected = rho_a * length
        bound = formula_bound(model.n_coords**2) * terms.max() / expected
        assert rel_err(mass, np.full(3, expected)) <= bound
    # a point mass on a slave (a sensor on its seat) adds to the translations' mass alone
    nodes = {1: (0.0, 0.0, 0.0), 2: (0.4, 0.0, 0.0), 3: (0.4, 0.0, 0.05)}
    bare, loaded = (
        frame("M", nodes, [(1, 2, 2)], material=STEEL, section=SQUARE, links=[(2, 3)], masses=m)
        for m in (None, {3: 0.25})
    )
    added = loaded.M - bare.M
    move = np.zeros(bare.n_coords)
    move[0::6] = 1.0  # every coordinate node moves along X
    terms = np.abs(move) @ np.abs(loaded.M) @ np.abs(move)
    assert abs(move @ added @ move - 0.25) <= 2 * formula_bound(bare.n_coords**2) * terms


def test_labels_follow_the_uff_rule_and_survive_a_file(tmp_path):
    assert dof_label("A", 12, "+X") == "A:12+X" and node_labels("A", 12)[-1] == "A:12+RZ"
    asm = frame_and_beam(n_elements=2)
    model = asm.models[0]
    outputs = [lab for lab in model.labels if lab.startswith(("A:2+", "A:3+"))]
    rng = np.random.default_rng(19)
    test = ImpactTest(
        rng.standard_normal((1, 64)),
        rng.standard_normal((1, len(outputs), 64)),
        fs=1 / DT,
        outputs=outputs,
        input="A:2+Z",
        quantity="velocity",
    )
    back = read_uff(write_uff(test, tmp_path / "frame.uff", binary=True))
    assert back.outputs == tuple(outputs) and back.input == "A:2+Z"
    np.testing.assert_array_equal(back.responses, test.responses)


def test_interior_nodes_are_numbered_after_the_given_ones():
    nodes = {1: (0.0, 0.0, 0.0), 5: (0.3, 0.0, 0.0), 7: (0.3, 0.0, 0.3)}
    coords = frame_nodes(nodes, [(1, 5, 3), Member(5, 7, 2)])
    assert list(coords) == [1, 5, 7, 8, 9, 10]
    # x_i + (x_j − x_i) s/n: three roundings
    np.testing.assert_allclose(coords[9], [0.2, 0.0, 0.0], rtol=formula_bound(3), atol=0)
    np.testing.assert_allclose(coords[10], [0.3, 0.0, 0.15], rtol=formula_bound(3), atol=0)
    model = frame("P", nodes, [(1, 5, 3), Member(5, 7, 2)], material=STEEL, section=SQUARE)
    assert model.labels[:6] == node_labels("P", 1) and model.labels[-1] == "P:10+RZ"
    assert model.n_coords == 36 and np.array_equal(model.observe, np.eye(36))


NODES = {1: (0.0, 0.0, 0.0), 2: (0.4, 0.0, 0.0)}


class TestBadInput:
    nodes = NODES

    def build(self, **kw):
        args = {"material": EN_AW_7075, "section": SQUARE, "nodes": self.nodes}
        args.update(kw)
        return frame("A", args.pop("nodes"), args.pop("members", [(1, 2)]), **args)

    def test_names_and_nodes(self):
        with pytest.raises(ValueError, match="name='TooLongName1'"):
            frame("TooLongName1", self.nodes, [(1, 2)], material=STEEL, section=SQUARE)
        with pytest.raises(ValueError, match="must not contain ':'"):
            frame("A:B", self.nodes, [(1, 2)], material=STEEL, section=SQUARE)
        with pytest.raises(ValueError, match="node id=0 must be a positive integer"):
            self.build(nodes={0: (0, 0, 0), 2: (1, 0, 0)}, members=[(0, 2)])
        with pytest.raises(ValueError, match=r"nodes\[2\]=.* must hold 3 coordinates"):
            self.build(nodes={1: (0, 0, 0), 2: (1, 0)})
        with pytest.raises(ValueError, match=r"direction='\+Q'"):
            dof_label("A", 1, "+Q")

    def test_members(self):
        with pytest.raises(ValueError, match=r"members\[0\] names node 3"):
            self.build(members=[(1, 3)])
        with pytest.raises(ValueError, match="zero length"):
            self.build(nodes={1: (0, 0, 0), 2: (0, 0, 0)})
        with pytest.raises(ValueError, match="parallel to the member axis"):
            self.build(members=[Member(1, 2, up=(2.0, 0.0, 0.0))])
        with pytest.raises(ValueError, match=r"members\[0\]='x'"):
            self.build(members=["x"])
        with pytest.raises(ValueError, match="n_elements=0"):
            Member(1, 2, 0)

    def test_links_and_constraints(self):
        nodes = {**self.nodes, 3: (0.4, 0.0, 0.1), 4: (0.4, 0.1, 0.1)}
        with pytest.raises(ValueError, match=r"node\(s\) \[3, 4\] of 'A' belong to no member"):
            self.build(nodes=nodes)
        with pytest.raises(ValueError, match="both master and slave"):
            self.build(nodes=nodes, links=[(2, 3), (3, 4)])
        with pytest.raises(ValueError, match="linked twice"):
            self.build(nodes=nodes, links=[(2, 3), (1, 3), (2, 4)])
        with pytest.raises(ValueError, match="a DOF of a linked slave"):
            self.build(nodes=nodes, links=[(2, 3), (2, 4)], fixed=["A:3+X"])
        with pytest.raises(ValueError, match="springs names 'A:9\\+X'"):
            self.build(springs={"A:9+X": 1.0})
        with pytest.raises(ValueError, match=r"masses\[2\]=-1"):
            self.build(masses={2: -1.0})

    def test_materials(self):
        odd = Material("odd", E=1e9, rho=1000.0)
        with pytest.raises(ValueError, match="'odd' has no Poisson ratio"):
            self.build(material=odd)
        assert self.build(material=odd, poisson=0.3).n_coords == 12
        with pytest.raises(ValueError, match=r"poisson=0\.5"):
            self.build(poisson=0.5)
        with pytest.raises(ValueError, match="theory='bernoulli'"):
            self.build(theory="bernoulli")
        with pytest.raises(ValueError, match="rayleigh="):
            self.build(rayleigh=(-1.0, 0.0))


# --------------------------------------------------------- IBS against the assembly
N = 600
PORTS = {"A": ("A:2+Z",), "B": ("B:4+Y",)}  # the load and response DOFs beside the interface


@pytest.fixture(scope="module")
def bolted():
    """The benchmark assembly (coarse mesh), its parts' Newmark IRFs in extended
    precision for every quantity, loads, and the assembled model's Newmark run."""
    asm = frame_and_beam(n_elements=2)
    irfs, dofs = {}, {}
    for model, name in zip(asm.models, "AB", strict=True):
        side = 0 if name == "A" else 1
        dofs[name] = (*(pair[side] for pair in asm.interface), *PORTS[name])
        idx = model.index(dofs[name])
        loads = np.zeros((len(model.labels), len(idx), N + 1))
        loads[idx, np.arange(len(idx)), 1] = 1.0 / DT
        run = newmark_run_ld(model, loads, DT)
        irfs[name] = {q: y[idx][:, :, 1:].astype(np.float64) for q, y in run.items()}
    forces = {"A:2+Z": hertz_pulse(N, 20), "B:4+Y": hertz_pulse(N, 30, peak=-40.0, start=50)}
    assembled = primal_assembly(asm.models, asm.interface)
    loads = np.zeros((len(assembled.labels), 1, N + 1))
    for lab, f in forces.items():
        loads[assembled.labels.index(lab), 0, 1:] = f[:N]  # f_N[k] = f[k − 1]
    truth = newmark_run_ld(assembled, loads, DT)
    return asm, irfs, dofs, forces, assembled, truth


def _parts(bolted, quantity, delay):
    _asm, irfs, dofs, *_ = bolted
    return [
        ImpulseResponse(irfs[n][quantity], DT, dofs[n], dofs[n], quantity, delay=delay)
        for n in "AB"
    ]


@pytest.mark.parametrize(
    ("quantity", "delay"),
    [("velocity", 1), ("velocity", 0), ("displacement", 1), ("acceleration", 0)],
)
def test_ibs_at_twelve_pairs_equals_the_assembled_frame(bolted, quantity, delay, roundoff):
    asm, _irfs, _dofs, forces, assembled, truth = bolted
    # delay 1: y[k] = y_N[k]; delay 0: y[k] = y_N[k + 1] (pyibs.models.newmark)
    run = truth[quantity][:, 0, 1 - delay : N + 1 - delay]
    ref = dict(zip(assembled.labels, run, strict=True))
    labels = ["A:2+Z", "B:4+Y", "A:1+RX", "A:3+Y", "B:2+RZ", "B:1+Z"]
    result = roundoff.coupling(_parts(bolted, quantity, delay), asm.interface, forces, ref, labels)
    assert result.stable and not result.shifted and result.delay == delay
    assert result.interface_forces.shape == (12, N)
    # every connection transmits forces and moments
    assert np.all(np.abs(result.interface_forces).max(axis=1) > 1e-3)


def test_newmark_response_of_delay_zero_is_one_step_later(bolted):
    asm, *_ = bolted
    model = asm.models[0]
    force = {"A:2+Z": hertz_pulse(40, 10)}
    one = newmark_response(model, force, DT, 41, "velocity")
    zero = newmark_response(model, force, DT, 40, "velocity", delay=0)
    np.testing.assert_array_equal(zero["A:2+Z"], one["A:2+Z"][1:])
    irf = newmark_irf(model, DT, 30, "velocity", dofs=["A:2+Z"], delay=0)
    assert irf.delay == 0
    np.testing.assert_array_equal(irf.data, newmark_irf(model, DT, 30, "velocity", ["A:2+Z"]).data)
    with pytest.raises(ValueError, match="delay=2"):
        newmark_irf(model, DT, 30, "velocity", dofs=["A:2+Z"], delay=2)


# -------------------------------------------------------------------- outputs=
def test_outputs_computes_the_same_responses_and_multipliers(bolted):
    asm, _irfs, _dofs, forces, *_ = bolted
    parts = _parts(bolted, "velocity", 1)
    full = couple(parts, asm.interface, forces)
    some = couple(parts, asm.interface, forces, outputs=["B:4+Y", "A:2+Z", "A:1+X"])
    assert some.labels == ("B:4+Y", "A:2+Z", "A:1+X")
    np.testing.assert_array_equal(some.interface_forces, full.interface_forces)
    np.testing.assert_array_equal(some.gaps, full.gaps)
    for lab in some.labels:
        np.testing.assert_array_equal(some.responses[lab], full.responses[lab])
    none = couple(parts, asm.interface, forces, outputs=[])
    assert none.responses == {} and none.stable
    np.testing.assert_array_equal(none.interface_forces, full.interface_forces)
    assert full.labels == tuple(lab for p in parts for lab in p.outputs)
    # the stepping solver and a short run take the same route
    short = couple(parts, asm.interface, forces, 100, method="stepping", outputs=["B:4+Y"])
    ref = couple(parts, asm.interface, forces, 100, method="stepping")
    np.testing.assert_array_equal(short.responses["B:4+Y"], ref.responses["B:4+Y"])


def test_outputs_are_checked(bolted):
    asm, _irfs, _dofs, forces, *_ = bolted
    parts = _parts(bolted, "velocity", 1)
    with pytest.raises(ValueError, match=r"outputs names unknown DOF\(s\) \['A:99\+X'\]"):
        couple(parts, asm.interface, forces, 50, outputs=["A:99+X"])
    with pytest.raises(ValueError, match="more than once"):
        couple(parts, asm.interface, forces, 50, outputs=["A:2+Z", "A:2+Z"])
    with pytest.raises(ValueError, match="not a string"):
        couple(parts, asm.interface, forces, 50, outputs="A:2+Z")
