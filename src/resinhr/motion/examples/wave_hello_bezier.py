# Choregraphe bezier export in Python.
# Written by resinhr; NAO V6 (NAOqi 2.8).
from naoqi import ALProxy
names = list()
times = list()
keys = list()

names.append("HeadYaw")
times.append([0.6, 2.4])
keys.append([[-0.25, [3, -0.2, 0], [3, 0.6, 0]], [0.0, [3, -0.6, 0], [3, 0, 0]]])

names.append("HeadPitch")
times.append([0.6, 1.6, 2.6])
keys.append([[-0.15, [3, -0.2, 0], [3, 0.3333333333, 0]], [-0.1, [3, -0.3333333333, -0.025], [3, 0.3333333333, 0.025]], [0.0, [3, -0.3333333333, 0], [3, 0, 0]]])

names.append("RShoulderPitch")
times.append([0.8, 2.2, 3.0])
keys.append([[-0.9, [3, -0.2666666667, 0], [3, 0.4666666667, 0]], [-0.9, [3, -0.4666666667, 0], [3, 0.2666666667, 0]], [1.4, [3, -0.2666666667, 0], [3, 0, 0]]])

names.append("RShoulderRoll")
times.append([0.8, 1.2, 1.6, 2.0, 2.4, 3.0])
keys.append([[-0.45, [3, -0.2666666667, 0], [3, 0.1333333333, 0]], [-0.15, [3, -0.1333333333, 0], [3, 0.1333333333, 0]], [-0.5, [3, -0.1333333333, 0], [3, 0.1333333333, 0]], [-0.15, [3, -0.1333333333, 0], [3, 0.1333333333, 0]], [-0.5, [3, -0.1333333333, 0], [3, 0.2, 0]], [-0.3, [3, -0.2, 0], [3, 0, 0]]])

names.append("RElbowYaw")
times.append([0.8, 3.0])
keys.append([[1.3, [3, -0.2666666667, 0], [3, 0.7333333333, 0]], [1.39, [3, -0.7333333333, 0], [3, 0, 0]]])

names.append("RElbowRoll")
times.append([0.8, 1.2, 1.6, 2.0, 2.4, 3.0])
keys.append([[1.2, [3, -0.2666666667, 0], [3, 0.1333333333, 0]], [0.75, [3, -0.1333333333, 0], [3, 0.1333333333, 0]], [1.2, [3, -0.1333333333, 0], [3, 0.1333333333, 0]], [0.75, [3, -0.1333333333, 0], [3, 0.1333333333, 0]], [1.2, [3, -0.1333333333, 0], [3, 0.2, 0]], [1.01, [3, -0.2, 0], [3, 0, 0]]])

names.append("RWristYaw")
times.append([0.8, 3.0])
keys.append([[0.6, [3, -0.2666666667, 0], [3, 0.7333333333, 0]], [0.0, [3, -0.7333333333, 0], [3, 0, 0]]])

names.append("RHand")
times.append([0.8, 2.4, 3.0])
keys.append([[0.95, [3, -0.2666666667, 0], [3, 0.5333333333, 0]], [0.95, [3, -0.5333333333, 0], [3, 0.2, 0]], [0.25, [3, -0.2, 0], [3, 0, 0]]])

try:
  # uncomment the following line and modify the IP if you use this script outside Choregraphe.
  # motion = ALProxy("ALMotion", IP, 9559)
  motion = ALProxy("ALMotion")
  motion.angleInterpolationBezier(names, times, keys)
except BaseException, err:
  print err
