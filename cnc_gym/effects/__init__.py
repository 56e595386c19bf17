"""Shop-floor nuisances: what makes one real machine, tool and part differ from the next.

One module an effect (its parameters, draws, per-machine state, contributions to a pass,
``info`` entries and corner of the observation bounds; the interface is
:mod:`cnc_gym.effects.base`). The built-in seven, registered here in this order:

| effect | drawn | default spread | physical signature | source |
|---|---|---|---|---|
| ``runout`` (:class:`Runout`) | per tool | offset e ~ U(2, 25) um, phase ~ U(0, 2 pi) | unequal chip load per flute: a once-per-revolution line in torque and current | Kline & DeVor 1983; Altintas 2012 sec. 2.4 |
| ``edge_spread`` (:class:`EdgeSpread`) | per tool | K_tc, K_rc, K_te, K_re x N(1, 7 %) | a sharp tool can cut with a worn one's torque | coating / edge-preparation spread (e.g. Denkena & Biermann 2014) |
| ``material`` (:class:`MaterialBatches`) | per part / batch | blank +-3 %, batch R_m 570-720 MPa (C45), a batch every 50 parts | the cutting level steps between batches | EN ISO 683-1 (C45 R_m range) |
| ``thermal`` (:class:`SpindleThermal`) | per tool (cold start) | rise 10-25 K, time constant 15-40 min; friction -1.2 %/K, k_t -0.12 %/K | the idle current falls over a warm-up | Bryan 1990; Harris & Kotzalas 2007; NdFeB remanence coefficient |
| ``sensors`` (:class:`SensorDrift`) | per tool / per pass | gain x N(1, 1 %), offset N(0, 2 noise std), random walk 0.25 N m/h on the torque, outliers 2e-5/sample, drops 1e-4/sample | biased, drifting features | drive current-sensor accuracy classes |
| ``wear_shape`` (:class:`WearShape`) | per tool | break-in and acceleration gains x lognormal(0, 0.3) | wear curves of different shape, same Taylor life | Trent & Wright 2000 sec. 7.3 |
| ``chipping`` (:class:`Chipping`) | per pass | hazard 0.5 % per pass at VB_lim, x e^8 per VB_lim; a 20-60 um jump on one flute | a sudden flute-to-flute imbalance | ISO 8688-2 (chipping as a tool-life criterion) |

A new effect is a module of the same shape: an :class:`Effect` subclass, registered with
:func:`register` when its module is imported (every process that runs a realism with it --
Ray workers, async vector envs -- must import it; a realism refuses an effect it cannot
find), switched on in a realism with ``Realism.with_effect`` -- no other file changes
(``tests/test_effects.py`` runs toy effects through the envs that way).
"""

from cnc_gym.effects import chipping, edge_spread, material, runout, sensors, thermal, wear_shape
from cnc_gym.effects.base import Effect, EffectSpec, get_effect, register, registered, unregister
from cnc_gym.effects.chipping import Chipping
from cnc_gym.effects.edge_spread import EdgeSpread
from cnc_gym.effects.hazard import EdgeHazard
from cnc_gym.effects.material import MaterialBatches
from cnc_gym.effects.runout import Runout
from cnc_gym.effects.sensors import SensorDrift
from cnc_gym.effects.thermal import SpindleThermal
from cnc_gym.effects.wear_shape import WearShape

#: The built-in effects, in their registry order (a realism's, the robustness profile's).
BUILT_IN = tuple(register(m.EFFECT, built_in=True).name for m in (runout, edge_spread, material, thermal, sensors, wear_shape,
                                                    chipping))

__all__ = ["BUILT_IN", "Chipping", "EdgeHazard", "EdgeSpread", "Effect", "EffectSpec", "MaterialBatches", "Runout",
           "SensorDrift", "SpindleThermal", "WearShape", "get_effect", "register", "registered", "unregister"]
