"""Two planar mechanisms driven toward the configuration where two assembly branches meet, with
their closed-chain torques in 80-digit arithmetic (mpmath), computed without loopdyn's method:
the closure in closed form (circle intersection, law of cosines) and τ_c by d'Alembert's
principle in the actuated coordinates,

    τ_c,k = Σ_links m (a_com − g) · ∂p_com/∂q_a,k + I φ̈ ∂φ/∂q_a,k,

every derivative taken numerically at 80 digits. Both move in the x–z plane, angles about −y
(from x toward z), gravity −z: the planar coordinates are (x, z)."""

import mpmath as mp

mp.mp.dps = 80
G = mp.mpf(-9.81)
# Steps of the numerical derivatives: far below the distance to the singular configuration
# (1e-12 at the least), far above the 80-digit rounding.
H = mp.mpf(10) ** -28


def inertial(mass, com, iyy):
    return (f'<inertial><origin xyz="{com!r} 0 0"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{iyy / 100!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{iyy!r}"/></inertial>')


def joint(name, kind, parent, child, x, axis="0 -1 0"):
    limit = '<limit lower="-1" upper="2" effort="1" velocity="1"/>' if kind == "prismatic" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x!r} 0 0"/><axis xyz="{axis}"/>{limit}</joint>')


class FiveBar:
    """Ground pivots (0, 0) and (D, 0); proximal links L1, L2 (actuated a1, a2), distal links
    L3, L4 (passive d1, d2) cut where they meet. Singular where the distal links are in line:
    |C1 C2| = L3 + L4."""
    D, L1, L2, L3, L4 = 1.0, 0.5, 0.45, 0.7, 0.6
    # (mass, com along the link, iyy about the com) of p1, p2, l1, l2
    LINKS = {"p1": (1.0, 0.25, 0.02), "p2": (0.9, 0.2, 0.015), "l1": (1.2, 0.35, 0.05), "l2": (0.8, 0.3, 0.025)}
    ACTUATED = ["a1", "a2"]
    PASSIVE = ["d1", "d2"]
    BRANCH = 1

    def closure(self, qa):
        """Absolute angles and pivot positions for actuated angles qa, or None if the loop
        cannot close."""
        a1, a2 = qa
        D, L1, L2, L3, L4 = (mp.mpf(v) for v in (self.D, self.L1, self.L2, self.L3, self.L4))
        c1 = (L1 * mp.cos(a1), L1 * mp.sin(a1))
        c2 = (D + L2 * mp.cos(a2), L2 * mp.sin(a2))
        dx, dz = c2[0] - c1[0], c2[1] - c1[1]
        d = mp.sqrt(dx * dx + dz * dz)
        a = (L3 * L3 - L4 * L4 + d * d) / (2 * d)
        h2 = L3 * L3 - a * a
        if h2 < 0:
            return None
        h = mp.sqrt(h2)
        ux, uz = dx / d, dz / d
        p = (c1[0] + a * ux - self.BRANCH * h * uz, c1[1] + a * uz + self.BRANCH * h * ux)
        phi3 = mp.atan2(p[1] - c1[1], p[0] - c1[0])
        phi4 = mp.atan2(p[1] - c2[1], p[0] - c2[0])
        return (a1, a2, phi3, phi4), ((0, 0), (D, 0), c1, c2)

    def gap(self, qa):
        """|C1 C2| − (L3 + L4): zero where the branches meet."""
        a1, a2 = qa
        c1 = (self.L1 * mp.cos(a1), self.L1 * mp.sin(a1))
        c2 = (self.D + self.L2 * mp.cos(a2), self.L2 * mp.sin(a2))
        return mp.sqrt((c2[0] - c1[0]) ** 2 + (c2[1] - c1[1]) ** 2) - (self.L3 + self.L4)

    def bodies(self, qa):
        """(mass, com (x, z), absolute angle, iyy) of every link with mass."""
        (a1, a2, phi3, phi4), (o1, o2, c1, c2) = self.closure(qa)
        out = []
        for name, phi, origin in (("p1", a1, o1), ("p2", a2, o2), ("l1", phi3, c1), ("l2", phi4, c2)):
            m, c, i = self.LINKS[name]
            out.append((m, (origin[0] + c * mp.cos(phi), origin[1] + c * mp.sin(phi)), phi, i))
        return out

    def tree_q(self, qa):
        """The tree's passive joint angles (relative), in PASSIVE order."""
        (a1, a2, phi3, phi4), _ = self.closure(qa)
        return [wrap(phi3 - a1), wrap(phi4 - a2)]

    def urdf(self):
        m = self.LINKS
        parts = ['<robot name="five_bar" xmlns:loop="https://github.com/loopdyn/urdf-loop">', '<link name="base_link"/>']
        for name in ("p1", "p2", "l1", "l2"):
            parts.append(f'<link name="{name}">{inertial(*m[name])}</link>')
        parts += [joint("a1", "continuous", "base_link", "p1", 0.0), joint("d1", "continuous", "p1", "l1", self.L1),
                  joint("a2", "continuous", "base_link", "p2", self.D), joint("d2", "continuous", "p2", "l2", self.L2),
                  f'<loop:loop_joint name="tip" type="revolute"><loop:parent link="l1" xyz="{self.L3!r} 0 0"/>'
                  f'<loop:child link="l2" xyz="{self.L4!r} 0 0"/><loop:axis xyz="0 -1 0"/></loop:loop_joint>',
                  '<loop:actuated joints="a1 a2"/>']
        qa = self.REFERENCE
        q = self.tree_q([mp.mpf(v) for v in qa])
        parts.append("<loop:reference>" + "".join(
            f'<loop:position joint="{n}" value="{float(v)!r}"/>' for n, v in zip(self.ACTUATED + self.PASSIVE, list(qa) + q))
            + "</loop:reference>")
        parts.append("</robot>")
        return "\n".join(parts)

    REFERENCE = (1.4, 1.2)

    def singular(self):
        """Actuated angles where the branches meet: a2 fixed, a1 found (80 digits)."""
        a2 = mp.mpf(self.REFERENCE[1])
        return mp.findroot(lambda a1: self.gap((a1, a2)), mp.mpf(1.7)), a2

    def toward(self, delta):
        """Actuated angles at distance delta (rad, in a1) from the singular configuration, on
        the side where the loop closes (as doubles: what a CSV gives)."""
        a1, a2 = self.singular()
        side = 1 if self.gap((a1 + mp.mpf(1e-6), a2)) < 0 else -1
        return [float(a1 + side * mp.mpf(delta)), float(a2)]


class SliderCrank:
    """A crank (passive, length R) at the origin, a rod (passive, length L), a piston along x
    driven by a prismatic joint; the rod's end is cut from the piston. Singular at the outer
    dead centre x = R + L."""
    R, L = 0.3, 0.7
    LINKS = {"crank": (1.0, 0.15, 0.01), "rod": (0.6, 0.35, 0.025)}
    PISTON = 1.5
    ACTUATED = ["slide"]
    PASSIVE = ["crank_joint", "rod_joint"]
    BRANCH = 1

    def closure(self, qa):
        (x,) = qa
        R, L = mp.mpf(self.R), mp.mpf(self.L)
        c = (R * R + x * x - L * L) / (2 * R * x)
        if abs(c) > 1:
            return None
        theta = self.BRANCH * mp.acos(c)
        crank_tip = (R * mp.cos(theta), R * mp.sin(theta))
        psi = mp.atan2(-crank_tip[1], x - crank_tip[0])
        return (x, theta, psi), crank_tip

    def bodies(self, qa):
        (x, theta, psi), tip = self.closure(qa)
        mc, cc, ic = self.LINKS["crank"]
        mr, cr, ir = self.LINKS["rod"]
        return [(mc, (cc * mp.cos(theta), cc * mp.sin(theta)), theta, ic),
                (mr, (tip[0] + cr * mp.cos(psi), tip[1] + cr * mp.sin(psi)), psi, ir),
                (self.PISTON, (x, mp.mpf(0)), mp.mpf(0), 0.0)]

    def tree_q(self, qa):
        (x, theta, psi), _ = self.closure(qa)
        return [wrap(theta), wrap(psi - theta)]

    REFERENCE = (0.8,)

    def urdf(self):
        mc = self.LINKS["crank"]
        mr = self.LINKS["rod"]
        parts = ['<robot name="slider_crank" xmlns:loop="https://github.com/loopdyn/urdf-loop">', '<link name="base_link"/>',
                 f'<link name="crank">{inertial(*mc)}</link>', f'<link name="rod">{inertial(*mr)}</link>',
                 f'<link name="piston">{inertial(self.PISTON, 0.0, 0.001)}</link>',
                 joint("crank_joint", "continuous", "base_link", "crank", 0.0),
                 joint("rod_joint", "continuous", "crank", "rod", self.R),
                 joint("slide", "prismatic", "base_link", "piston", 0.0, axis="1 0 0"),
                 f'<loop:loop_joint name="pin" type="revolute"><loop:parent link="rod" xyz="{self.L!r} 0 0"/>'
                 f'<loop:child link="piston" xyz="0 0 0"/><loop:axis xyz="0 -1 0"/></loop:loop_joint>',
                 '<loop:actuated joints="slide"/>']
        q = self.tree_q([mp.mpf(v) for v in self.REFERENCE])
        parts.append("<loop:reference>" + "".join(
            f'<loop:position joint="{n}" value="{float(v)!r}"/>'
            for n, v in zip(self.ACTUATED + self.PASSIVE, list(self.REFERENCE) + q)) + "</loop:reference>")
        parts.append("</robot>")
        return "\n".join(parts)

    def singular(self):
        return (mp.mpf(self.R) + mp.mpf(self.L),)

    def toward(self, delta):
        (x,) = self.singular()
        return [float(x - mp.mpf(delta))]


def wrap(a):
    while a > mp.pi:
        a -= 2 * mp.pi
    while a <= -mp.pi:
        a += 2 * mp.pi
    return a


def tau_c(mech, qa, dqa, ddqa):
    """Closed-chain torques (forces) of the actuated joints at (qa, q̇a, q̈a)."""
    qa = [mp.mpf(v) for v in qa]
    dqa = [mp.mpf(v) for v in dqa]
    ddqa = [mp.mpf(v) for v in ddqa]
    n = len(qa)

    def at(t):
        return [qa[k] + dqa[k] * t + ddqa[k] * t * t / 2 for k in range(n)]

    def component(k_body, which):
        def f(x):
            b = mech.bodies(x)[k_body]
            return b[1][0] if which == 0 else b[1][1] if which == 1 else b[2]
        return f

    def second(f):
        """d²/dt² f(q_a(t)) at t = 0, central differences at 80 digits."""
        return (f(at(H)) - 2 * f(at(0)) + f(at(-H))) / (H * H)

    def partial(f, k):
        e = [H if j == k else 0 for j in range(n)]
        return (f([qa[j] + e[j] for j in range(n)]) - f([qa[j] - e[j] for j in range(n)])) / (2 * H)

    out = []
    for k in range(n):
        total = mp.mpf(0)
        for b, (m, _, _, i) in enumerate(mech.bodies(qa)):
            fx, fz, fphi = component(b, 0), component(b, 1), component(b, 2)
            ax, az, alpha = second(fx), second(fz), second(fphi)
            total += m * (ax * partial(fx, k) + (az - G) * partial(fz, k)) + mp.mpf(i) * alpha * partial(fphi, k)
        out.append(total)
    return out


def floor(mech, qa, dqa, ddqa):
    """What double precision can do at best: the change of τ_c and of the passive positions
    when each actuated position moves by one rounding of its own size (2⁻⁵³ relative),
    largest over the joints. Returns (τ_c, its floor, passive q, their floor)."""
    base = tau_c(mech, qa, dqa, ddqa)
    q = mech.tree_q([mp.mpf(v) for v in qa])
    worst_tau = worst_q = mp.mpf(0)
    for k in range(len(qa)):
        moved = [mp.mpf(v) for v in qa]
        moved[k] = moved[k] * (1 + mp.mpf(2) ** -53)
        worst_tau = max(worst_tau, max(abs(a - b) for a, b in zip(tau_c(mech, moved, dqa, ddqa), base)))
        worst_q = max(worst_q, max(abs(a - b) for a, b in zip(mech.tree_q(moved), q)))
    return base, worst_tau, q, worst_q
