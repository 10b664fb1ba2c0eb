# The 44 feature points of Wu & Ju (2016) on the iBUG 68-point markup
# (0-based indices). An entry that is a list is the mean of those landmarks
# (the upper and lower lid middles lie between two iBUG points).
name: capture44
source: ibug68
groups:
  jaw: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
  brows: [17, 21, 22, 26]
  eyes: [36, [37, 38], 39, [40, 41], 42, [43, 44], 45, [46, 47]]
  nose: [27, 28, 29, 30, 31, 32, 33, 34, 35]
  mouth: [48, 50, 51, 52, 54, 56, 57, 58]
# The face region: jaw line, closed above the brows (indices into the 44 points).
outline: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 18, 17, 16, 15]
# Optional holes (indices into the 44 points).
holes:
  mouth: [36, 37, 38, 39, 40, 41, 42, 43]
  left_eye: [19, 20, 21, 22]
  right_eye: [23, 24, 25, 26]
# Points that move with the head but hardly with the expression (indices into
# the 44 points): the top of the jaw line by the ears, the eye corners and the
# nose. Retargeting estimates the head's motion from them.
stable: [0, 14, 19, 21, 23, 25, 27, 28, 29, 30, 31, 32, 33, 34, 35]
