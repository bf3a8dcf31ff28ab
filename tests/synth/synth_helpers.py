"""Shared bits of the synth tests."""

from pathlib import Path

CMU_WALK = Path(__file__).resolve().parents[3] / "shared" / "motion" / "cmu_02_01_walk.bvh"

TINY_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LeftUpLeg
  {
    OFFSET 1 -1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 -4 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 10 0 0 0 0 0 0 0
1 10 0 90 0 0 90 0 0
"""
