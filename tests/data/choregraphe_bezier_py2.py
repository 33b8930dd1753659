# Choregraphe bezier export in Python.
from naoqi import ALProxy
names = list()
times = list()
keys = list()

names.append("HeadPitch")
times.append([0.52, 1.2, 2.04])
keys.append([[-0.15, [3, -0.173333, 0], [3, 0.226667, 0]], [0.12, [3, -0.226667, 0], [3, 0.28, 0]], [0, [3, -0.28, 0], [3, 0, 0]]])

names.append("LShoulderPitch")
times.append([0.6, 1.4, 2.2])
keys.append([[ 0.80000, [ 3, -0.20000, 0.00000], [ 3, 0.26667, 0.00000]], [ 1.10000, [ 3, -0.26667, -0.10000], [ 3, 0.26667, 0.10000]], [ 1.40000, [ 3, -0.26667, 0.00000], [ 3, 0.00000, 0.00000]]])

names.append("LShoulderRoll")
times.append([0.6, 2.2])
keys.append([[0.45, [3, -0.2, 0], [3, 0.533333, 0]], [0.3, [3, -0.533333, 0], [3, 0, 0]]])

names.append("LHand")
times.append([0.6, 2.2])
keys.append([[0.9, [3, -0.2, 0], [3, 0.533333, 0]], [0.25, [3, -0.533333, 0], [3, 0, 0]]])

try:
  # uncomment the following line and modify the IP if you use this script outside Choregraphe.
  # motion = ALProxy("ALMotion", IP, 9559)
  motion = ALProxy("ALMotion")
  motion.angleInterpolationBezier(names, times, keys)
except BaseException, err:
  print err
