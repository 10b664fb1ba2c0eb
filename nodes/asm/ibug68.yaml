# The iBUG 68-point markup (0-based), as the Active Shape Model needs it.
# contours: chains whose neighbours give each landmark's profile normal.
# groups: index ranges [first, last] used by the evaluation.
# mirror: the landmark each one becomes in the horizontally flipped image.
name: ibug68
points: 68
contours:
  jaw: {points: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16], closed: false}
  right_brow: {points: [17, 18, 19, 20, 21], closed: false}
  left_brow: {points: [22, 23, 24, 25, 26], closed: false}
  nose_bridge: {points: [27, 28, 29, 30], closed: false}
  nose_base: {points: [31, 32, 33, 34, 35], closed: false}
  right_eye: {points: [36, 37, 38, 39, 40, 41], closed: true}
  left_eye: {points: [42, 43, 44, 45, 46, 47], closed: true}
  outer_lips: {points: [48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59], closed: true}
  inner_lips: {points: [60, 61, 62, 63, 64, 65, 66, 67], closed: true}
groups:
  jaw: [0, 16]
  brows: [17, 26]
  nose: [27, 35]
  eyes: [36, 47]
  mouth: [48, 67]
# NME is normalised by the distance between these two (outer eye corners).
normalise_by: [36, 45]
mirror: [16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0,
         26, 25, 24, 23, 22, 21, 20, 19, 18, 17,
         27, 28, 29, 30, 35, 34, 33, 32, 31,
         45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40,
         54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55,
         64, 63, 62, 61, 60, 67, 66, 65]
