# Choregraphe simplified export in Python.
# Written by resinhr; NAO V6 (NAOqi 2.8).
from naoqi import ALProxy

names = list()
times = list()
keys = list()

names.append("HeadPitch")
times.append([0.8, 1.8])
keys.append([0.25, 0.0])

names.append("LShoulderPitch")
times.append([0.8, 1.8])
keys.append([0.9, 1.4])

names.append("LShoulderRoll")
times.append([0.8, 1.8])
keys.append([0.7, 0.3])

names.append("LElbowRoll")
times.append([0.8, 1.8])
keys.append([-0.5, -1.01])

names.append("RShoulderPitch")
times.append([0.8, 1.8])
keys.append([0.9, 1.4])

names.append("RShoulderRoll")
times.append([0.8, 1.8])
keys.append([-0.7, -0.3])

names.append("RElbowRoll")
times.append([0.8, 1.8])
keys.append([0.5, 1.01])

try:
    # uncomment the following line and modify the IP if you use this script outside Choregraphe.
    # motion = ALProxy("ALMotion", IP, 9559)
    motion = ALProxy("ALMotion")
    motion.angleInterpolation(names, keys, times, True)
except BaseException as err:
    print(err)
