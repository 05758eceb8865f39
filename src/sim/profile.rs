//! Command profiles (MODEL.md §8): smooth ramps, knot profiles, raised-cosine bumps.
