#!/usr/bin/env python3
"""Writes the Pinocchio model of a URDF (as the `pin` wheel builds it) as plain text, one joint
per line, so that benches/pinocchio_timing.cpp built header-only with -march=native can rebuild
the very same model without linking the wheel's library (whose Eigen alignment differs):
  <parent> <shortname> <axis x y z> <placement: R row-major (9), p (3)> <m> <c (3)> <I: xx xy yy xz yz zz>
usage: pinocchio_dump.py URDF"""
import sys

import pinocchio as pin

model = pin.buildModelFromUrdf(sys.argv[1])
for i in range(1, model.njoints):
    j = model.joints[i]
    # The axis, from the joint's motion subspace S (angular part, or linear for a prismatic).
    data = j.createData()
    j.calc(data, pin.neutral(model))
    s = data.S.flatten()
    axis = s[3:6] if abs(s[3:6]).sum() > 0 else s[0:3]
    x, y = model.jointPlacements[i], model.inertias[i]
    ii = y.inertia
    fields = [model.parents[i], j.shortname(), *axis, *x.rotation.flatten(), *x.translation,
              y.mass, *y.lever, ii[0, 0], ii[0, 1], ii[1, 1], ii[0, 2], ii[1, 2], ii[2, 2]]
    print(" ".join(repr(float(f)) if not isinstance(f, str) else f for f in fields))
