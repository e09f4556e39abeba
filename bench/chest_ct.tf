# airway wall seen from inside (../shared/data/README.md): opacity 0 up to
# -700 HU, 0.6 at -450 HU, 1.0 at 200 HU. value r g b a
-1024 0 0 0 0
-700 0 0 0 0
-450 0.9 0.6 0.5 0.6
200 1 0.9 0.8 1
3071 1 1 1 1
