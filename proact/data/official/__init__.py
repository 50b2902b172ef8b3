"""The authors' data layout (ProAct-Official): G1 BVH hierarchy, audio-motion and SeG text layouts."""
