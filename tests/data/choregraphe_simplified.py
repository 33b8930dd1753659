# Choregraphe simplified export in Python.
from naoqi import ALProxy

names = list()
times = list()
keys = list()

names.append("HeadYaw")
times.append([0.6, 1.4])
keys.append([0.3, 0.0])

names.append("LElbowRoll")
times.append([0.6, 1.4])
keys.append([-0.6, -1.01])

try:
    motion = ALProxy("ALMotion")
    motion.angleInterpolation(names, keys, times, True)
except BaseException as err:
    print(err)
