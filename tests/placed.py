"""Hand-placed world states for sensor and collision tests."""
import jax.numpy as jnp
import numpy as np

from sbotlab.engine import world


def placed_state(pos_l, head_l_deg, pos_r, head_r_deg, aperture=(1.0, 1.0), **fields):
    """A fresh trial state with both robots put where the test says (positions in cm, headings in degrees).

    Any other State field (``gripper``, ``ready``, ...) can be set too; it keeps the field's dtype.
    """
    p = world.Params(net=None, world=world.WorldParams())
    s = world.reset(p, np.zeros(2, np.uint32), 0.0, 0.0, 30.0)
    h = np.radians([head_l_deg, head_r_deg])
    fields = {k: jnp.asarray(np.asarray(v, dtype=getattr(s, k).dtype)) for k, v in fields.items()}
    return s._replace(
        pos=jnp.asarray(np.array([pos_l, pos_r], np.float32)),
        head=jnp.asarray(np.stack([np.cos(h), np.sin(h)], axis=1).astype(np.float32)),
        aperture=jnp.asarray(np.array(aperture, np.float32)),
        **fields,
    )
