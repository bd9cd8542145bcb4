"""Independent derivation of the paper's equations of motion with sympy's KanesMethod.

The model is built from the paper's ingredients only: body 1-2-3 orientation (Eq. 11), the
kinematical equations of Eq. 5, generalized speeds U1..U3 = body rates and U4..U6 = N-velocity
of the mass centre (Eqs. 8-9), the load-cell force applied at point C (offset from Bcm), the
load-cell moment, gravity, linear drag (Eqs. 2, 4) and a wind force. Kane's equations (Eq. 10)
give dU/dt, compared with the C++ core at random states.
"""

import numpy as np
import pytest
import sympy as sp
from sympy.physics import mechanics as me

from quadhil import _dynamics as dyn

q1, q2, q3, x, y, z = me.dynamicsymbols("q1 q2 q3 x y z")
u = me.dynamicsymbols("u1:7")
m, g, Ixx, Iyy, Izz = sp.symbols("m g Ixx Iyy Izz", positive=True)
rx, ry, rz = sp.symbols("rx ry rz")
kx, ky, kz, cx, cy, cz = sp.symbols("kx ky kz cx cy cz")
Fx, Fy, Fz, Mx, My, Mz, Wx, Wy, Wz = sp.symbols("Fx Fy Fz Mx My Mz Wx Wy Wz")


def eq11(a, b, c):
    """B_R_N of the paper's Eq. 11 (v_B = B_R_N v_N), written out term by term."""
    c1, s1, c2, s2, c3, s3 = sp.cos(a), sp.sin(a), sp.cos(b), sp.sin(b), sp.cos(c), sp.sin(c)
    return sp.Matrix(
        [
            [c2 * c3, s3 * c1 + s1 * s2 * c3, s1 * s3 - s2 * c1 * c3],
            [-s3 * c2, c1 * c3 - s1 * s2 * s3, s1 * c3 + s2 * s3 * c1],
            [s2, -s1 * c2, c1 * c2],
        ]
    )


def eq5_rates(U1, U2, U3, qry, qrz):
    """Eq. 5: body 1-2-3 angle rates from the body rates."""
    return [
        (sp.cos(qrz) * U1 - sp.sin(qrz) * U2) / sp.cos(qry),
        sp.sin(qrz) * U1 + sp.cos(qrz) * U2,
        U3 + sp.tan(qry) * (sp.sin(qrz) * U2 - sp.cos(qrz) * U1),
    ]


@pytest.fixture(scope="module")
def model():
    N = me.ReferenceFrame("N")
    B = me.ReferenceFrame("B")
    B.orient_body_fixed(N, (q1, q2, q3), "123")
    omega_from_angles = B.ang_vel_in(N)
    B.set_ang_vel(N, u[0] * B.x + u[1] * B.y + u[2] * B.z)  # Eq. 9

    origin = me.Point("O")
    origin.set_vel(N, 0)
    Bcm = origin.locatenew("Bcm", x * N.x + y * N.y + z * N.z)
    Bcm.set_vel(N, u[3] * N.x + u[4] * N.y + u[5] * N.z)  # Eq. 8
    C = Bcm.locatenew("C", -(rx * B.x + ry * B.y + rz * B.z))  # r_C/Bcm = -r_Bcm/C
    C.v2pt_theory(Bcm, N, B)

    qd = eq5_rates(u[0], u[1], u[2], q2, q3)
    kd = [q1.diff() - qd[0], q2.diff() - qd[1], q3.diff() - qd[2],
          x.diff() - u[3], y.diff() - u[4], z.diff() - u[5]]

    body = me.RigidBody("quad", Bcm, B, m, (me.inertia(B, Ixx, Iyy, Izz), Bcm))
    loads = [
        (C, Fx * B.x + Fy * B.y + Fz * B.z),  # load-cell force, applied at C
        (B, Mx * B.x + My * B.y + Mz * B.z - (cx * u[0] * B.x + cy * u[1] * B.y + cz * u[2] * B.z)),
        (Bcm, m * g * N.z - (kx * u[3] * N.x + ky * u[4] * N.y + kz * u[5] * N.z)
         + Wx * N.x + Wy * N.y + Wz * N.z),
    ]
    kane = me.KanesMethod(N, q_ind=[q1, q2, q3, x, y, z], u_ind=u, kd_eqs=kd)
    kane.kanes_equations([body], loads)
    udot = kane.mass_matrix.LUsolve(kane.forcing)
    args = [q1, q2, q3, *u, m, g, Ixx, Iyy, Izz, rx, ry, rz, kx, ky, kz, cx, cy, cz,
            Fx, Fy, Fz, Mx, My, Mz, Wx, Wy, Wz]
    return {
        "N": N,
        "B": B,
        "omega_from_angles": omega_from_angles,
        "udot": sp.lambdify(args, udot, "numpy"),
    }


def test_sympy_body123_is_eq11(model):
    assert sp.simplify(model["B"].dcm(model["N"]) - eq11(q1, q2, q3)) == sp.zeros(3, 3)


def test_eq5_is_the_kinematics_of_body123(model):
    """Substituting Eq. 5 into the angular velocity of the 1-2-3 rotation gives U1..U3 on b-hat."""
    B = model["B"]
    U1, U2, U3 = sp.symbols("U1:4")
    rates = eq5_rates(U1, U2, U3, q2, q3)
    w = model["omega_from_angles"].subs({q1.diff(): rates[0], q2.diff(): rates[1], q3.diff(): rates[2]})
    components = [sp.simplify(w.dot(axis)) for axis in (B.x, B.y, B.z)]
    assert components == [U1, U2, U3]


def test_accelerations_match_kane(model, record_property):
    rng = np.random.default_rng(2024)
    worst = 0.0
    for _ in range(25):
        a, b = rng.uniform(0.005, 0.03, 2)
        moments = rng.permutation([a, b, rng.uniform(abs(a - b), a + b)])  # triangle inequality
        p = dyn.BodyParams(
            mass=rng.uniform(0.5, 2.5),
            inertia=moments,
            r_cm_c=rng.uniform(-0.1, 0.1, 3),
            drag_force=rng.uniform(0.0, 2.0, 3),
            drag_moment=rng.uniform(0.0, 0.3, 3),
            gravity=9.80665,
        )
        angles = rng.uniform([-np.pi, -1.3, -np.pi], [np.pi, 1.3, np.pi])
        rates, vel = rng.normal(0, 3, 3), rng.normal(0, 4, 3)
        wrench, wind = rng.normal(0, 8, 6), rng.normal(0, 2, 3)

        body = dyn.RigidBody(p)
        body.reset(pos=rng.normal(0, 5, 3), vel=vel, quat=dyn.body123_to_quat(angles), rates=rates)
        body.set_wind(wind)
        acc, ang_acc = body.acceleration(wrench)

        expected = np.asarray(
            model["udot"](*angles, *rates, *vel, p.mass, p.gravity, *p.inertia, *p.r_cm_c,
                          *p.drag_force, *p.drag_moment, *wrench, *wind),
            dtype=float,
        ).ravel()
        got = np.concatenate([ang_acc, acc])
        worst = max(worst, np.max(np.abs(got - expected)) / max(1.0, np.max(np.abs(expected))))
    record_property("kane_max_relative_disagreement", float(worst))
    print(f"\nlargest disagreement with the sympy KanesMethod derivation: {worst:.3e} (relative)")
    assert worst < 1e-12
