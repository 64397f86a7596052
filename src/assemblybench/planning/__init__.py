"""Assembly-by-disassembly planning on part meshes in the assembled pose.

`plan_assembly(meshes, config)` finds an assembly order and, per part, a
collision-free path (T poses, k = 0 free, k = T-1 assembled) using only the
geometry: collision (`collision`), motion primitives (`motions`), path search
(`search`), the sequence (`sequence`), resampling (`resample`) and motion
categories (`categories`).
"""

from .categories import CATEGORIES, categorize
from .config import CategoryConfig, PlannerConfig, TrajectoryConfig
from .resample import resample_path
from .sequence import PlanResult, plan_assembly

__all__ = ["CATEGORIES", "CategoryConfig", "PlanResult", "PlannerConfig", "TrajectoryConfig",
           "categorize", "plan_assembly", "resample_path"]
